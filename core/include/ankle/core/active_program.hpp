// Active training and strength tests on the load cells (docs/training-modes.md): what a therapist
// asks for (isometric: hold an angle while the patient pushes; isokinetic: move one axis at a set
// speed whatever the patient does; isotonic, assist-as-needed and active range of motion: the
// foot follows an admittance, admittance.hpp), validated once against the patient's limits
// (throws PlanError naming the field), and what each contraction or repetition measured. The
// motion that runs it cycle by cycle is active_motion.hpp (interactive_motion.hpp for the
// admittance modes).
#pragma once

#include <array>

#include <cstdint>
#include <optional>
#include <string_view>

#include "ankle/core/admittance.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/patient_torque.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/core/units.hpp"

namespace ankle::core {

enum class ActiveKind : std::uint8_t {
  isometric,
  isokinetic,
  isotonic,          ///< active-resistive: the foot moves when the push exceeds a resistance
  assist_as_needed,  ///< a plan followed through a virtual spring whose stiffness adapts
  active_rom,        ///< transparent: the patient moves as far as they can each way
};
/// Whether the foot follows an admittance (the patient moves it) in this kind.
[[nodiscard]] constexpr bool is_admittance(ActiveKind k) noexcept {
  return k == ActiveKind::isotonic || k == ActiveKind::assist_as_needed ||
         k == ActiveKind::active_rom;
}
[[nodiscard]] std::string_view to_string(ActiveKind k) noexcept;
[[nodiscard]] std::optional<ActiveKind> active_kind_from_string(std::string_view name) noexcept;

/// Isokinetic: whether the patient pushes along the motion (concentric: the muscle shortens) or
/// against it (eccentric: it lengthens under load).
enum class Contraction : std::uint8_t { concentric, eccentric };
[[nodiscard]] std::string_view to_string(Contraction c) noexcept;
[[nodiscard]] std::optional<Contraction> contraction_from_string(std::string_view name) noexcept;

/// The side tested, as the clinic's records keep it.
enum class Side : std::uint8_t { unknown, left, right };
[[nodiscard]] std::string_view to_string(Side s) noexcept;
[[nodiscard]] std::optional<Side> side_from_string(std::string_view name) noexcept;

/// The fastest isokinetic speed: the admittance's 25 °/s, the device's 30 °/s
/// (SafetyLimits::angular_speed_rad_s, the supervisor's cap) less the servo's overshoot. At
/// 30 °/s a relaxed patient's stroke overshot the cap and was stopped as speed_exceeded.
inline constexpr double kMaxIsokineticSpeedRadS = kAdmittanceSpeedRadS;
inline constexpr double kMinIsokineticSpeedRadS = deg_to_rad(2.0);
/// The isokinetic ramps' acceleration: 45 °/s², 75 % of the device's 60 °/s² (room for the
/// servo's tracking, as a plan's pause ramp keeps 80 %).
inline constexpr double kIsokineticAccelRadS2 = deg_to_rad(45.0);
/// At least this much of every isokinetic stroke is at the set speed.
inline constexpr double kMinConstantSpeedRangeRad = deg_to_rad(2.0);
/// The largest torque a therapist may allow a patient on any axis; the device's own torque
/// limit at the pose (its legs' force limit through the Jacobian) bounds it further.
inline constexpr double kMaxActiveTorqueNm = 150.0;
inline constexpr double kMinActiveTorqueNm = 5.0;
/// A contraction or repetition is "at the device's limit" when a leg's force reached this share
/// of the force limit in it: what the patient gave beyond it the device did not hold, so the
/// peak is the device's, not the patient's.
inline constexpr double kDeviceLimitShare = 0.9;
/// The spasm check's rise rate: a healthy maximal voluntary contraction of the plantar flexors
/// rises at up to about 250 N·m/s; a patient's setting may be lower (a weak patient whose
/// spasms are slow), never below kMinSpasmRateNmS.
inline constexpr double kDefaultSpasmRateNmS = 300.0;
inline constexpr double kMinSpasmRateNmS = 20.0;
inline constexpr double kMaxSpasmRateNmS = 1000.0;

/// The most angles one isometric session holds in turn.
inline constexpr int kMaxIsometricAngles = 5;

struct IsometricSpec {
  double angle_rad = 0.0;  ///< the (first) angle held on the mode's axis (the others at neutral)
  /// The angles held after the first, in order (then_angle_count of them): at each the zero is
  /// taken again, the patient relaxed there, and every contraction of every direction is made.
  std::array<double, kMaxIsometricAngles - 1> then_angles_rad{};
  int then_angle_count = 0;
  int contractions_per_direction = 3;
  double contraction_s = 5.0;
  double rest_s = 10.0;
  AssessmentDirections directions = AssessmentDirections::both;

  [[nodiscard]] int angle_count() const noexcept { return 1 + then_angle_count; }
  /// The k-th angle held (0: angle_rad).
  [[nodiscard]] double angle(int k) const noexcept {
    return k <= 0 ? angle_rad : then_angles_rad[static_cast<std::size_t>(k - 1)];
  }
};

struct IsokineticSpec {
  double speed_rad_s = deg_to_rad(15.0);
  /// The range: from negative_rad on the negative side to positive_rad on the positive side
  /// (magnitudes), inside the patient's ROM less the margin.
  double positive_rad = deg_to_rad(15.0);
  double negative_rad = deg_to_rad(10.0);
  int repetitions = 3;  ///< each: one stroke towards positive, one back towards negative
  Contraction positive_stroke = Contraction::concentric;
  Contraction negative_stroke = Contraction::concentric;
  double rest_s = 1.0;  ///< at the negative end before each repetition
};

/// The virtual dynamics of the admittance modes (bounds: admittance_limits() at the loop rate
/// and the torque filter).
struct VirtualDynamics {
  double inertia_kg_m2 = 0.5;
  double damping_nm_s_rad = 10.0;
};

/// Isotonic: M·θ̈ + B·θ̇ = τ_patient − τ_resist·sign(θ̇), with a dead band, between walls at the
/// range's ends; it ends after `repetitions` strokes each way or `duration_s`.
struct IsotonicSpec {
  VirtualDynamics dynamics;
  double resist_nm = 5.0;
  double positive_rad = deg_to_rad(15.0);
  double negative_rad = deg_to_rad(10.0);
  int repetitions = 5;
  double duration_s = 60.0;
};

/// A stroke counts when the foot moved at least this far before it turned or stopped.
inline constexpr double kMinStrokeRad = deg_to_rad(3.0);

/// Assist-as-needed: M·θ̈ + B·θ̇ + K·(θ − θ_plan(t)) = τ_patient along today's plan, K lowered
/// at `adapt_per_s` of its way to min_stiffness while the patient leads (ahead of the plan) and
/// raised at the same share towards max_stiffness while they fall behind by more than
/// `behind_rad`.
struct AssistSpec {
  PlanSpec plan;
  VirtualDynamics dynamics{0.5, 5.0};
  double min_stiffness_nm_rad = 20.0;
  double max_stiffness_nm_rad = 400.0;
  double adapt_per_s = 1.0;
  double behind_rad = deg_to_rad(0.5);
};

/// Active range of motion: a light, transparent admittance; the patient moves as far as they
/// can towards each direction in turn for `attempt_s`, within walls at their limits less the
/// margin.
struct ActiveRomSpec {
  VirtualDynamics dynamics{0.5, 6.0};
  double attempt_s = 8.0;
  AssessmentDirections directions = AssessmentDirections::both;
};

struct ActiveSpec {
  ActiveKind kind = ActiveKind::isometric;
  Motion motion = Motion::plantarflexion_dorsiflexion;
  Side side = Side::unknown;
  IsometricSpec isometric;
  IsokineticSpec isokinetic;
  IsotonicSpec isotonic;
  AssistSpec assist;
  ActiveRomSpec rom;
  /// The patient's torque bound on every axis (the supervisor's, e.g. their measured peak
  /// plus 30 %), never above the device's torque limit at the pose.
  double torque_limit_nm = 60.0;
  /// The fastest rise of the torque that is not a spasm (the supervisor's spasm check).
  double spasm_rate_nm_s = kDefaultSpasmRateNmS;
  TorqueEstimateSettings torque;
};

/// A validated active program for one patient.
class ActiveProgram {
 public:
  /// Validates `spec` against the patient's ROM less `margin_rad`, `sample_hz` the loop rate
  /// (the torque filter's cut-off must suit it); throws PlanError naming the field.
  /// `passive`: the relaxed ankle's curve from the patient's last assessment (or none).
  ActiveProgram(const ActiveSpec& spec, const RomLimits& rom, double margin_rad, double sample_hz,
                const PassiveTorqueCurve& passive = {});

  [[nodiscard]] const ActiveSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] ActiveKind kind() const noexcept { return spec_.kind; }
  [[nodiscard]] int axis() const noexcept { return axis_of(spec_.motion); }
  [[nodiscard]] double sample_hz() const noexcept { return sample_hz_; }
  /// The torque estimate each run starts from (built and checked here, copied by the run).
  [[nodiscard]] const PatientTorqueEstimator& estimator() const noexcept { return estimator_; }
  /// The directions pushed in, in order (isometric), and how many.
  [[nodiscard]] int direction_count() const noexcept { return direction_count_; }
  [[nodiscard]] int direction_sign(int index) const noexcept { return signs_[index]; }
  /// The isokinetic ramps' length (each end of a stroke), s.
  [[nodiscard]] double ramp_s() const noexcept;
  /// How long the program takes at most (positioning, tare, the protocol, the way back).
  [[nodiscard]] double max_duration_s() const noexcept;
  /// The fastest the program commands on its axis (the supervisor's mode speed limit).
  [[nodiscard]] double speed_limit_rad_s() const noexcept;
  /// The admittance modes' virtual dynamics, walls and resistance (validated), and the plan
  /// assist-as-needed follows.
  [[nodiscard]] const AdmittanceParameters& admittance() const noexcept { return admittance_; }
  [[nodiscard]] const AdmittanceLimits& stability_limits() const noexcept { return limits_; }
  [[nodiscard]] const Plan* plan() const noexcept { return plan_ ? &*plan_ : nullptr; }
  /// The patient's passive range each way (their limits, from the last assessment).
  [[nodiscard]] double passive_rom_rad(int sign) const noexcept {
    return sign > 0 ? passive_positive_rad_ : passive_negative_rad_;
  }

 private:
  ActiveSpec spec_;
  double sample_hz_ = 500.0;
  PatientTorqueEstimator estimator_;
  std::array<int, 2> signs_{1, -1};
  int direction_count_ = 2;
  AdmittanceParameters admittance_;
  AdmittanceLimits limits_;
  std::optional<Plan> plan_;
  double passive_positive_rad_ = 0.0, passive_negative_rad_ = 0.0;

  void validate_admittance(const RomLimits& rom, double margin_rad);
};

/// What one isometric contraction or one isokinetic stroke measured. Torques are the
/// patient's, in the direction they were asked to push (positive: that way).
struct ActiveResult {
  ActiveKind kind = ActiveKind::isometric;
  int index = 0;  ///< 0-based: contraction of its direction, or repetition
  int sign = 1;   ///< isometric: the direction pushed; isokinetic: the direction moved
  Contraction contraction = Contraction::concentric;  ///< isokinetic
  double peak_nm = 0.0;
  double mean_nm = 0.0;
  double time_to_peak_s = 0.0;    ///< isometric: from the contraction's start
  double angle_rad = 0.0;         ///< isometric: the mean angle held; isokinetic: at the peak
  double angle_error_rad = 0.0;   ///< isometric: the largest departure from the set angle
  double work_j = 0.0;            ///< isokinetic: the patient's work in the stroke (≥ 0)
  double mean_power_w = 0.0;      ///< isokinetic: work over the stroke's time
  double mean_speed_rad_s = 0.0;  ///< isokinetic: measured, outside the ramps
  double duration_s = 0.0;
  bool at_device_limit = false;  ///< a leg reached kDeviceLimitShare of its force limit
  // The admittance modes (isotonic stroke, assist-as-needed plan cycle, active ROM direction).
  /// isotonic: (|τ| − τ_resist)/B for the stroke's mean push, what the virtual dynamics predict
  double predicted_speed_rad_s = 0.0;
  double robot_work_j = 0.0;      ///< assist-as-needed: the device's positive work on the foot
  double patient_share = 0.0;     ///< assist-as-needed: patient's positive work over all positive
  double tracking_rms_rad = 0.0;  ///< assist-as-needed (angle_error_rad: the largest)
  double stiffness_min_nm_rad = 0.0, stiffness_mean_nm_rad = 0.0, stiffness_max_nm_rad = 0.0;
  double passive_rom_rad = 0.0;  ///< active ROM: the passive range that way (angle_rad: active)
  bool passivity_stop = false;   ///< the passivity observer stopped the mode in this one
};

}  // namespace ankle::core
