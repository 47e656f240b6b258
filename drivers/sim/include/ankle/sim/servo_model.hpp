// The simulated actuator's position loop (docs/can.md): second order, natural frequency 3 Hz,
// damping 0.15 (the lumped drive, strap and foot compliance), with velocity and acceleration
// limits. Abrupt changes of the commanded acceleration ring at the natural frequency.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ankle::sim {

struct ServoParameters {
  double natural_frequency_hz = 3.0;
  double damping_ratio = 0.15;
  double max_velocity_m_s = 0.25;
  double max_accel_m_s2 = 5.0;
  double substep_s = 0.0002;
};

class ServoModel {
 public:
  explicit ServoModel(ServoParameters p = {}) : p_(p) {}
  void reset(double position_m) noexcept {
    x_ = position_m;
    v_ = 0.0;
  }
  /// Follows `target_m` for `dt_s` (semi-implicit Euler in fixed substeps).
  void step(double target_m, double dt_s) noexcept {
    const double wn = 2 * std::numbers::pi * p_.natural_frequency_hz;
    for (double t = 0.0; t < dt_s - 1e-12; t += p_.substep_s) {
      const double h = std::min(p_.substep_s, dt_s - t);
      double a = wn * wn * (target_m - x_) - 2 * p_.damping_ratio * wn * v_;
      a = std::clamp(a, -p_.max_accel_m_s2, p_.max_accel_m_s2);
      v_ = std::clamp(v_ + a * h, -p_.max_velocity_m_s, p_.max_velocity_m_s);
      x_ += v_ * h;
    }
  }
  /// Decelerates to rest at `decel_m_s2` (quick stop); true once at rest.
  bool stop(double decel_m_s2, double dt_s) noexcept {
    const double dv = decel_m_s2 * dt_s;
    v_ = std::abs(v_) <= dv ? 0.0 : v_ - std::copysign(dv, v_);
    x_ += v_ * dt_s;
    return v_ == 0.0;
  }
  void hold() noexcept { v_ = 0.0; }
  [[nodiscard]] double position_m() const noexcept { return x_; }
  [[nodiscard]] double velocity_m_s() const noexcept { return v_; }

 private:
  ServoParameters p_;
  double x_ = 0.0, v_ = 0.0;
};

}  // namespace ankle::sim
