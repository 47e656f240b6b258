// A point-to-point move of the pose, from a possibly moving start (pose, rate, acceleration)
// to rest at a target: one quintic per axis over a common duration, chosen so the move stays
// within speed and acceleration bounds. The control loop homes, returns to neutral and
// rejoins a plan with it. Planned and sampled noexcept and allocation-free.
#pragma once

#include <array>

#include "ankle/core/kinematics.hpp"

namespace ankle::core {

struct TransferLimits {
  double rate_rad_s = 0.17453292519943295;   ///< 10 °/s: well inside the device's 30 °/s
  double accel_rad_s2 = 0.3490658503988659;  ///< 20 °/s²
  double min_duration_s = 0.2;
};

struct TransferState {
  Pose pose = Pose::Zero();
  Vec3 rate_rad_s = Vec3::Zero();
  Vec3 accel_rad_s2 = Vec3::Zero();
};

class Transfer {
 public:
  /// At rest at the origin, zero duration.
  Transfer() = default;
  /// From `start` to rest at `target`. The duration grows from the minimum-jerk estimate
  /// until every sampled speed and acceleration lies within `limits` (or a 60 s cap).
  [[nodiscard]] static Transfer plan(const TransferState& start, const Pose& target,
                                     const TransferLimits& limits) noexcept;

  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  /// The state at time t from the start, clamped to [0, duration].
  [[nodiscard]] TransferState sample(double t_s) const noexcept;
  [[nodiscard]] const Pose& target() const noexcept { return target_; }

 private:
  void fit(const TransferState& start, double duration_s) noexcept;
  /// Largest |rate| and |accel| over the move, sampled.
  void peaks(double& rate, double& accel) const noexcept;
  std::array<std::array<double, 6>, 3> c_{};  // per axis, ascending powers of t
  double duration_s_ = 0.0;
  Pose target_ = Pose::Zero();
};

}  // namespace ankle::core
