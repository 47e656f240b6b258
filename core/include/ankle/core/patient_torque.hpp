// The patient's own torque on the foot plate, from the load cells (docs/training-modes.md):
//   τ_patient = −(Jᵀf − τ_passive(θ) − τ_offset), low-pass filtered,
// Jᵀf being the torque the legs hold against the patient (core::leg_torque_nm, as the
// assessment measures it), τ_passive(θ) the resistance of the patient's relaxed ankle at the
// angle (their last assessment's torque–angle curve, or zero), and τ_offset the torque held at
// rest at the start of the session (the foot's weight, the load cells' offsets: the assessment's
// zero), only over a window in which the torque and the foot were still (a patient pushing
// during it would shift every reading after; the window is retaken a few times, then the zero
// fails). The sign is the patient's: positive when they push the foot plate towards the axis's
// positive direction (plantarflexion, inversion, adduction), as a dynamometer reports it.
// Built once; step() is noexcept and allocation-free.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include "ankle/core/geometry.hpp"
#include "ankle/core/low_pass.hpp"
#include "ankle/core/units.hpp"

namespace ankle::core {

/// The default cut-off of the torque's low-pass: above the 3 to 8 Hz of voluntary effort and a
/// spasm's rise, below the servo's ringing and the load cells' noise.
inline constexpr double kDefaultTorqueCutoffHz = 15.0;
/// How long the torque is averaged at rest for its offset; the rest check covers the same
/// window. Twice the assessment's kAssessmentTareS: the spread of a slow effort near its peak
/// grows with the window's square (docs/training-modes.md, "The zero at rest").
inline constexpr double kTorqueTareS = 1.0;
/// The most Jᵀf − τ_passive may vary (largest less smallest sample) on any axis over a tare
/// window that counts as rest: a relaxed foot's cells vary by hundredths of a N·m, a patient's
/// effort by N·m.
inline constexpr double kRestSpreadNm = 1.0;
/// The most the measured pose may move (largest less smallest) on any axis over the window.
inline constexpr double kRestMotionRad = deg_to_rad(0.2);
/// How many windows the zero is tried over before it fails.
inline constexpr int kTareAttempts = 4;

/// One point of a relaxed ankle's resistance curve, as an assessment measured it: the angle as
/// a magnitude, the resistance against the motion there (both from neutral out).
struct PassivePoint {
  double angle_rad = 0.0;
  double resistance_nm = 0.0;
};

/// τ_passive(θ) on one axis: the resistance the legs hold against the relaxed ankle at θ, in the
/// legs' sign (as Jᵀf), interpolated linearly on each direction's curve and held flat beyond
/// its last point. Empty (zero everywhere) without an assessment.
class PassiveTorqueCurve {
 public:
  static constexpr std::size_t kMaxPoints = 128;

  PassiveTorqueCurve() = default;
  /// `axis` 0..2; `positive` and `negative` the curves of the axis's positive and negative
  /// directions, angles increasing (an assessment's way out). Longer curves are resampled to
  /// kMaxPoints. Throws std::invalid_argument on an axis outside 0..2 or angles not increasing.
  PassiveTorqueCurve(int axis, std::span<const PassivePoint> positive,
                     std::span<const PassivePoint> negative);

  [[nodiscard]] int axis() const noexcept { return axis_; }
  [[nodiscard]] bool empty() const noexcept { return counts_[0] == 0 && counts_[1] == 0; }
  /// The legs' torque against the relaxed ankle at `pose` (only the curve's axis is nonzero).
  [[nodiscard]] Vec3 held_nm(const Vec3& pose) const noexcept;

 private:
  [[nodiscard]] double resistance_nm(int direction, double magnitude_rad) const noexcept;

  int axis_ = 0;
  std::array<std::array<PassivePoint, kMaxPoints>, 2> points_{};
  std::array<std::size_t, 2> counts_{};
};

struct TorqueEstimateSettings {
  double cutoff_hz = kDefaultTorqueCutoffHz;
  double tare_s = kTorqueTareS;
  double rest_spread_nm = kRestSpreadNm;
  double rest_motion_rad = kRestMotionRad;
  int tare_attempts = kTareAttempts;
};

class PatientTorqueEstimator {
 public:
  /// Taring, with no passive curve, filtered at the default cut-off at 500 Hz.
  PatientTorqueEstimator() : PatientTorqueEstimator({}, 500.0, PassiveTorqueCurve{}) {}
  /// Throws std::invalid_argument on a cut-off the loop rate cannot have (LowPass2), a tare
  /// time below one cycle, a rest bound not above zero or fewer than one attempt.
  PatientTorqueEstimator(const TorqueEstimateSettings& settings, double sample_hz,
                         const PassiveTorqueCurve& passive);

  /// A new session: the offset is measured again over the next tare_s of samples (the foot at
  /// rest), during which the estimate is zero. A window whose torque or pose varied beyond the
  /// rest bounds is not taken: the next tare_s is tried, up to tare_attempts windows.
  void restart() noexcept;
  /// One cycle: the measured pose and the legs' torque Jᵀf at it. Returns the filtered estimate.
  const Vec3& step(const Vec3& measured_pose, const Vec3& held_torque_nm) noexcept;

  [[nodiscard]] bool tared() const noexcept { return tared_; }
  /// Every window tried had the patient pushing or the foot moving: no zero, the estimate stays
  /// zero (the program must not go on).
  [[nodiscard]] bool tare_failed() const noexcept { return failed_; }
  /// The windows tried so far (the one under way included).
  [[nodiscard]] int tare_attempt() const noexcept { return attempt_; }
  [[nodiscard]] const Vec3& offset_nm() const noexcept { return offset_nm_; }
  /// The unfiltered estimate of the last step.
  [[nodiscard]] const Vec3& raw_nm() const noexcept { return raw_nm_; }
  /// The filtered estimate of the last step.
  [[nodiscard]] const Vec3& filtered_nm() const noexcept { return filtered_nm_; }
  [[nodiscard]] double cutoff_hz() const noexcept { return settings_.cutoff_hz; }
  [[nodiscard]] const PassiveTorqueCurve& passive() const noexcept { return passive_; }

 private:
  TorqueEstimateSettings settings_;
  PassiveTorqueCurve passive_;
  std::array<LowPass2, 3> filters_{};
  void begin_window() noexcept;
  [[nodiscard]] bool window_at_rest() const noexcept;

  int tare_samples_ = 1, tare_count_ = 0, attempt_ = 0;
  bool tared_ = false, failed_ = false;
  Vec3 tare_sum_nm_ = Vec3::Zero();
  Vec3 tare_min_nm_ = Vec3::Zero(), tare_max_nm_ = Vec3::Zero();
  Vec3 pose_min_ = Vec3::Zero(), pose_max_ = Vec3::Zero();
  Vec3 offset_nm_ = Vec3::Zero();
  Vec3 raw_nm_ = Vec3::Zero();
  Vec3 filtered_nm_ = Vec3::Zero();
};

}  // namespace ankle::core
