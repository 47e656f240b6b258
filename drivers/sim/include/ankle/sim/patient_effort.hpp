// The simulated patient's voluntary effort (docs/training-modes.md, "The simulated patient"): a
// scripted torque per pose axis that the patient's muscles add to the passive ankle: none, a
// constant push, a ramp to a maximum with fatigue, a sinusoid, contractions with rests (a patient
// following a therapist's count), or random bursts (seeded), after an optional relaxed lead-in
// at each session's start (the zero at rest, docs/training-modes.md). The device bounds what it
// delivers to what the legs' force limit allows at the pose (SimDevice,
// SimConfig::max_leg_force_n). Deterministic: the same script and seed give the same effort at the
// same time.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace ankle::sim {

enum class EffortKind : std::uint8_t { none, constant, ramp, sinusoid, contractions, bursts };
[[nodiscard]] std::string_view to_string(EffortKind k) noexcept;
[[nodiscard]] std::optional<EffortKind> effort_kind_from_string(std::string_view name) noexcept;

/// The largest voluntary torque a script may ask for on an axis: a strong adult's
/// plantarflexion (isometric peaks of 100 to 150 N·m are reported); the device delivers less
/// where its legs cannot hold it.
inline constexpr double kMaxScriptedEffortNm = 150.0;

/// One axis's script. Times are device seconds since power-on. The torque is the patient's:
/// positive pushes the foot plate towards the axis's positive direction.
struct EffortScript {
  EffortKind kind = EffortKind::none;
  double torque_nm = 0.0;  ///< the push, the ramp's maximum, the amplitude, a burst's height
  double start_s = 0.0;    ///< nothing before
  /// ramp: time from 0 to torque_nm; contractions and bursts: each one's rise and fall.
  double rise_s = 1.0;
  /// ramp: after the maximum, the share of it lost per second (fatigue), down to 20 %.
  double fatigue_per_s = 0.0;
  double frequency_hz = 0.5;  ///< sinusoid
  /// contractions: push for on_s, rest for off_s; after `per_direction` of them the
  /// direction changes (0: never).
  double on_s = 3.0, off_s = 3.0;
  int per_direction = 0;
  /// bursts: on average this many per second, each lasting on_s, height uniform in
  /// [0.5, 1]·torque_nm and sign random; seeded.
  double bursts_per_s = 1.0;
  std::uint64_t seed = 1;

  /// Throws std::invalid_argument naming the field when a value is out of its bounds.
  void validate() const;
};

/// The scripts of the three pose axes (α, β, γ), evaluated at a time.
class PatientEffort {
 public:
  PatientEffort() = default;
  /// `rest_s`: the patient's relaxed lead-in (0 to 60 s; throws std::invalid_argument naming
  /// rest_s beyond): nothing for rest_s from power-on and from each relax_from(), then the
  /// scripts, their times counted from the lead-in's end.
  explicit PatientEffort(const std::array<EffortScript, 3>& scripts, double rest_s = 0.0);

  /// A session starts at `t_s` (device seconds): a patient with a lead-in lets go of what they
  /// were doing over kLetGoS, relaxes until rest_s after `t_s` (while the program takes its
  /// zero at rest), then begins their script anew, as one does at the therapist's "relax ...
  /// now push". Without a lead-in nothing changes.
  void relax_from(double t_s) noexcept {
    if (rest_s_ <= 0.0) return;
    previous_origin_s_ = origin_s_;
    letting_go_ = true;
    origin_s_ = t_s;
  }
  /// How long a patient takes to let go at a start: smoothly, as a muscle relaxes, so that the
  /// let-go is no spasm (its fastest fall of 12 N·m is 38 N·m/s).
  static constexpr double kLetGoS = 0.5;
  [[nodiscard]] double rest_s() const noexcept { return rest_s_; }

  [[nodiscard]] bool any() const noexcept;
  /// The voluntary torque asked for on each axis at `t_s`, N·m.
  [[nodiscard]] std::array<double, 3> torque_nm(double t_s) const noexcept;
  [[nodiscard]] const std::array<EffortScript, 3>& scripts() const noexcept { return scripts_; }

 private:
  [[nodiscard]] static double axis_torque_nm(const EffortScript& s, double t_s) noexcept;
  std::array<EffortScript, 3> scripts_{};
  double rest_s_ = 0.0;
  double origin_s_ = 0.0;           ///< power-on, or the last relax_from()
  double previous_origin_s_ = 0.0;  ///< the script let go of at origin_s_ (letting_go_)
  bool letting_go_ = false;
};

}  // namespace ankle::sim
