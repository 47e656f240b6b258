// Uniformly sampled single-axis motion, from a plan or from measurements, and the signal
// processing that turns a measured angle into speed and acceleration (docs/planning.md: zero-phase
// 2nd-order Butterworth at 10 Hz, then central differences). Not real-time code.
#pragma once

#include <span>
#include <vector>

#include "ankle/core/plan.hpp"

namespace ankle::core {

/// Samples at t_k = t0 + k·dt. Signed angle on one axis (rad) and its derivatives.
struct MotionSeries {
  double t0_s = 0.0;
  double dt_s = 0.0;
  std::vector<double> angle, omega, accel, jerk;
  [[nodiscard]] std::size_t size() const noexcept { return angle.size(); }
  [[nodiscard]] double time(std::size_t k) const noexcept {
    return t0_s + dt_s * static_cast<double>(k);
  }
};

/// The plan's analytic angle, speed, acceleration and jerk at `rate_hz` over its whole
/// duration (both ends included).
[[nodiscard]] MotionSeries sample_plan(const Plan& plan, double rate_hz);

/// A measured angle: low-passed (zero phase) at `cutoff_hz`, then differentiated three
/// times by central differences. Throws std::invalid_argument on fewer than 8 samples or a
/// cutoff at or above Nyquist.
[[nodiscard]] MotionSeries from_measured_angle(std::span<const double> angle_rad, double t0_s,
                                               double rate_hz, double cutoff_hz = 10.0);

/// Central differences inside, one-sided at the ends.
[[nodiscard]] std::vector<double> differentiate(std::span<const double> x, double dt);

/// Zero-phase 2nd-order Butterworth low-pass (forward-backward, odd-extended edges with
/// steady-state initial conditions, as scipy's filtfilt does).
[[nodiscard]] std::vector<double> butterworth_filtfilt(std::span<const double> x, double rate_hz,
                                                       double cutoff_hz);

}  // namespace ankle::core
