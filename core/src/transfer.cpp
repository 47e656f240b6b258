#include "ankle/core/transfer.hpp"

#include <algorithm>
#include <cmath>

#include "ankle/core/units.hpp"

namespace ankle::core {

TransferState Transfer::sample(double t_s) const noexcept {
  TransferState s;
  const double t = std::clamp(t_s, 0.0, duration_s_);
  if (t < brake_s_) {
    // Braking: v = v0·(1 + cos(πt/T_b))/2, from the start's speed to rest.
    const double w = kPi / brake_s_;
    s.pose = start_pose_ + v0_ * 0.5 * (t + std::sin(w * t) / w);
    s.rate_rad_s = v0_ * 0.5 * (1.0 + std::cos(w * t));
    s.accel_rad_s2 = -v0_ * 0.5 * w * std::sin(w * t);
    return s;
  }
  if (quintic_s_ <= 0.0) {
    s.pose = target_;
    return s;
  }
  // Rest to rest: minimum jerk, p = p_b + h·(10u³ − 15u⁴ + 6u⁵), u = τ/T.
  const double u = (t - brake_s_) / quintic_s_;
  const Vec3 h = target_ - braked_pose_;
  const double shape = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
  const double dshape = 30.0 * u * u * (1.0 + u * (-2.0 + u)) / quintic_s_;
  const double ddshape = 60.0 * u * (1.0 + u * (-3.0 + 2.0 * u)) / (quintic_s_ * quintic_s_);
  s.pose = braked_pose_ + h * shape;
  s.rate_rad_s = h * dshape;
  s.accel_rad_s2 = h * ddshape;
  return s;
}

Transfer Transfer::plan(const TransferState& start, const Pose& target,
                        const TransferLimits& limits) noexcept {
  Transfer tr;
  tr.target_ = target;
  tr.start_pose_ = start.pose;
  tr.v0_ = start.rate_rad_s;
  // First come to rest from the start's speed within the acceleration bound (a moving start
  // must never be carried further by a polynomial that only bends back later), then move
  // rest to rest. The start's acceleration is not continued: braking begins at once.
  const double v = tr.v0_.cwiseAbs().maxCoeff();
  tr.brake_s_ = v > 0.0 ? std::max(0.05, kPi * v / (2.0 * limits.accel_rad_s2)) : 0.0;
  tr.braked_pose_ = start.pose + tr.v0_ * (tr.brake_s_ / 2.0);
  const double distance = (target - tr.braked_pose_).cwiseAbs().maxCoeff();
  // Minimum-jerk peaks: speed 1.875·h/T, acceleration (10/√3)·h/T².
  const double duration =
      distance > 0.0 ? std::max({limits.min_duration_s, 1.875 * distance / limits.rate_rad_s,
                                 std::sqrt(10.0 / std::sqrt(3.0) * distance / limits.accel_rad_s2)})
                     : (v > 0.0 ? 0.0 : limits.min_duration_s);
  tr.quintic_s_ = duration;
  tr.duration_s_ = tr.brake_s_ + duration;
  return tr;
}

}  // namespace ankle::core
