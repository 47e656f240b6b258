// A training plan (docs/planning.md): one anatomical axis, repeated cycles of two excursions (out
// to +θ⁺ and back, out to −θ⁻ and back), with holds at the ends, warm-up widening and asymmetric
// amplitudes. Built once (validated, may allocate); sampled allocation-free.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/core/kinematics.hpp"
#include "ankle/core/profile.hpp"

namespace ankle::core {

enum class Motion : std::uint8_t {
  plantarflexion_dorsiflexion,  ///< pose axis 0 (α)
  inversion_eversion,           ///< pose axis 1 (β)
  adduction_abduction,          ///< pose axis 2 (γ)
};
[[nodiscard]] std::string_view to_string(Motion motion) noexcept;
[[nodiscard]] std::optional<Motion> motion_from_string(std::string_view name) noexcept;
[[nodiscard]] constexpr int axis_of(Motion m) noexcept {
  return static_cast<int>(m);
}

/// What a therapist asks for, in SI units.
struct PlanSpec {
  Motion motion = Motion::plantarflexion_dorsiflexion;
  ProfileKind profile = ProfileKind::blended;
  double amplitude_rad = 0.0;               ///< θ⁺, positive direction
  std::optional<double> amplitude_neg_rad;  ///< θ⁻ (magnitude); θ⁺ when absent; 0 = one-sided
  double omega_max_rad_s = 0.0;             ///< ω_m
  double ramp_s = 0.0;                      ///< T_1
  int cycles = 1;
  double hold_s = 0.0;    ///< rest at each end of the motion
  int warmup_cycles = 0;  ///< the first cycles widen from warmup_start_fraction
  double warmup_start_fraction = 0.5;
};

/// Presets (docs/planning.md): "paper" (blended, ω_m 0.09 rad/s, T_1 2 s, θ 0.45 rad) and the
/// paper's Table 1 sine presets "table1-x", "table1-y", "table1-z" (analysis only: x and z exceed
/// the default ROM).
[[nodiscard]] std::optional<PlanSpec> preset(std::string_view name);
[[nodiscard]] std::vector<std::string_view> preset_names();

/// A plan that cannot be built, naming the offending field (API name, e.g. "ramp_s").
class PlanError : public std::invalid_argument {
 public:
  PlanError(std::string field, const std::string& message)
      : std::invalid_argument(field + ": " + message), field_(std::move(field)) {}
  [[nodiscard]] const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

/// One excursion placed in plan time.
struct PlannedExcursion {
  double t0_s = 0.0;
  double sign = 1.0;  ///< +1 out to +θ, −1 out to −θ
  int cycle = 0;
  Excursion shape;
  [[nodiscard]] double t1_s() const noexcept { return t0_s + shape.duration_s(); }
  [[nodiscard]] double peak_time_s() const noexcept { return t0_s + shape.peak_time_s(); }
};

class Plan {
 public:
  /// Validates and lays out the excursions; throws PlanError.
  explicit Plan(const PlanSpec& spec);

  [[nodiscard]] const PlanSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] int axis() const noexcept { return axis_of(spec_.motion); }
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const std::vector<PlannedExcursion>& excursions() const noexcept {
    return excursions_;
  }
  /// Notes that do not stop the plan from being built ("sine_not_at_rest").
  [[nodiscard]] const std::vector<std::string>& warnings() const noexcept { return warnings_; }

  /// Signed angle on the plan's axis and its derivatives at plan time t (clamped to the
  /// plan). noexcept, allocation-free: O(log n) over the excursions.
  [[nodiscard]] MotionState sample(double t_s) const noexcept;
  /// Largest |ω| and |α| along the plan (computed when it is built).
  [[nodiscard]] double peak_omega_rad_s() const noexcept { return peak_omega_rad_s_; }
  [[nodiscard]] double peak_accel_rad_s2() const noexcept { return peak_accel_rad_s2_; }
  /// The cycle (repetition, 0-based) that plan time t belongs to: holds belong to the cycle
  /// of the excursion before them. noexcept, allocation-free.
  [[nodiscard]] int cycle_at(double t_s) const noexcept;
  /// The full pose for an angle on the plan's axis.
  [[nodiscard]] Pose pose(double angle_rad) const noexcept {
    Pose p = Pose::Zero();
    p[axis()] = angle_rad;
    return p;
  }

 private:
  [[nodiscard]] const PlannedExcursion& excursion_at(double t_s) const noexcept;
  PlanSpec spec_;
  std::vector<PlannedExcursion> excursions_;
  std::vector<std::string> warnings_;
  double duration_s_ = 0.0;
  double peak_omega_rad_s_ = 0.0, peak_accel_rad_s2_ = 0.0;
};

/// A plan sample with the actuator commands: what the control loop needs per cycle.
struct TrajectorySample {
  MotionState motion;
  Pose pose;
  IkSolution ik;
};

/// Plan sample + IK; noexcept and allocation-free (benchmark planning/sample_ik).
[[nodiscard]] TrajectorySample sample_trajectory(const Plan& plan, const Kinematics& kinematics,
                                                 double t_s) noexcept;

}  // namespace ankle::core
