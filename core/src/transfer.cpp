#include "ankle/core/transfer.hpp"

#include <algorithm>
#include <cmath>

namespace ankle::core {
namespace {
constexpr int kPeakSamples = 64;
constexpr double kMaxDurationS = 60.0;
constexpr double kGrowth = 1.15;
}  // namespace

void Transfer::fit(const TransferState& start, double duration_s) noexcept {
  duration_s_ = duration_s;
  const double t = duration_s;
  for (int a = 0; a < 3; ++a) {
    // Quintic with p(0), v(0), a(0) from the start and p(T) = target, v(T) = a(T) = 0.
    const double h = target_[a] - start.pose[a];
    const double v0 = start.rate_rad_s[a];
    const double a0 = start.accel_rad_s2[a];
    auto& c = c_[static_cast<std::size_t>(a)];
    c[0] = start.pose[a];
    c[1] = v0;
    c[2] = a0 / 2.0;
    c[3] = (20.0 * h - 12.0 * v0 * t - 3.0 * a0 * t * t) / (2.0 * t * t * t);
    c[4] = (-30.0 * h + 16.0 * v0 * t + 3.0 * a0 * t * t) / (2.0 * t * t * t * t);
    c[5] = (12.0 * h - 6.0 * v0 * t - a0 * t * t) / (2.0 * t * t * t * t * t);
  }
}

TransferState Transfer::sample(double t_s) const noexcept {
  TransferState s;
  if (duration_s_ <= 0.0) {
    s.pose = target_;
    return s;
  }
  const double t = std::clamp(t_s, 0.0, duration_s_);
  for (int a = 0; a < 3; ++a) {
    const auto& c = c_[static_cast<std::size_t>(a)];
    s.pose[a] = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    s.rate_rad_s[a] = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])));
    s.accel_rad_s2[a] = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]));
  }
  return s;
}

void Transfer::peaks(double& rate, double& accel) const noexcept {
  rate = accel = 0.0;
  for (int k = 0; k <= kPeakSamples; ++k) {
    const TransferState s = sample(duration_s_ * k / kPeakSamples);
    rate = std::max(rate, s.rate_rad_s.cwiseAbs().maxCoeff());
    accel = std::max(accel, s.accel_rad_s2.cwiseAbs().maxCoeff());
  }
}

Transfer Transfer::plan(const TransferState& start, const Pose& target,
                        const TransferLimits& limits) noexcept {
  Transfer tr;
  tr.target_ = target;
  const double distance = (target - start.pose).cwiseAbs().maxCoeff();
  // Minimum-jerk peaks: speed 1.875·h/T, acceleration 5.7735·h/T².
  double duration = std::max({limits.min_duration_s, 1.875 * distance / limits.rate_rad_s,
                              std::sqrt(5.7735 * distance / limits.accel_rad_s2)});
  for (;;) {
    tr.fit(start, duration);
    double rate = 0.0, accel = 0.0;
    tr.peaks(rate, accel);
    // A start already beyond a bound cannot be helped: the move must not make it worse.
    const double rate_bound =
        std::max(limits.rate_rad_s, start.rate_rad_s.cwiseAbs().maxCoeff() * (1.0 + 1e-9));
    const double accel_bound =
        std::max(limits.accel_rad_s2, start.accel_rad_s2.cwiseAbs().maxCoeff() * (1.0 + 1e-9));
    if ((rate <= rate_bound && accel <= accel_bound) || duration >= kMaxDurationS) break;
    duration = std::min(kMaxDurationS, duration * kGrowth);
  }
  return tr;
}

}  // namespace ankle::core
