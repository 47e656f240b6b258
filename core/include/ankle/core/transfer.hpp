// A point-to-point move of the pose, from a possibly moving start to rest at a target: first
// a cosine brake from the start's speed to rest within the acceleration bound, then a
// minimum-jerk move (quintic, rest to rest) whose duration keeps speed and acceleration
// within bounds exactly. The control loop homes, returns to neutral and rejoins a plan with
// it. Planned and sampled noexcept and allocation-free.
#pragma once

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
  /// From `start` to rest at `target`. Speeds never exceed max(limit, the start's speed);
  /// accelerations stay within the limit (the start's own acceleration is not continued).
  [[nodiscard]] static Transfer plan(const TransferState& start, const Pose& target,
                                     const TransferLimits& limits) noexcept;

  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  /// The state at time t from the start, clamped to [0, duration].
  [[nodiscard]] TransferState sample(double t_s) const noexcept;
  [[nodiscard]] const Pose& target() const noexcept { return target_; }

 private:
  double brake_s_ = 0.0, quintic_s_ = 0.0, duration_s_ = 0.0;
  Pose start_pose_ = Pose::Zero(), braked_pose_ = Pose::Zero(), target_ = Pose::Zero();
  Vec3 v0_ = Vec3::Zero();
};

}  // namespace ankle::core
