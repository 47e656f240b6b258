#include "ankle/core/motion_series.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ankle/core/units.hpp"

namespace ankle::core {
namespace {

struct Biquad {
  double b0, b1, b2, a1, a2;
};

Biquad butterworth_lowpass(double rate_hz, double cutoff_hz) {
  // Bilinear transform with pre-warping of the analogue prototype 1/(s² + √2 s + 1).
  const double k = std::tan(kPi * cutoff_hz / rate_hz);
  const double norm = 1.0 / (1.0 + std::sqrt(2.0) * k + k * k);
  const double b0 = k * k * norm;
  return {b0, 2 * b0, b0, 2 * (k * k - 1) * norm, (1 - std::sqrt(2.0) * k + k * k) * norm};
}

// Direct form II transposed, starting in the steady state of a constant input x[0].
void filter_in_place(const Biquad& f, std::vector<double>& x) {
  if (x.empty()) return;
  double z2 = (f.b2 - f.a2) * x[0];
  double z1 = (f.b1 - f.a1) * x[0] + z2;
  for (double& v : x) {
    const double in = v;
    const double out = f.b0 * in + z1;
    z1 = f.b1 * in - f.a1 * out + z2;
    z2 = f.b2 * in - f.a2 * out;
    v = out;
  }
}

}  // namespace

MotionSeries sample_plan(const Plan& plan, double rate_hz) {
  if (!(rate_hz > 0.0 && rate_hz <= 100000.0))
    throw std::invalid_argument("rate_hz: must be in (0, 100000]");
  MotionSeries s;
  s.dt_s = 1.0 / rate_hz;
  const auto n = static_cast<std::size_t>(std::floor(plan.duration_s() * rate_hz + 1e-9)) + 1;
  s.angle.reserve(n);
  s.omega.reserve(n);
  s.accel.reserve(n);
  s.jerk.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const MotionState m = plan.sample(s.time(k));
    s.angle.push_back(m.angle);
    s.omega.push_back(m.omega);
    s.accel.push_back(m.accel);
    s.jerk.push_back(m.jerk);
  }
  return s;
}

std::vector<double> differentiate(std::span<const double> x, double dt) {
  const std::size_t n = x.size();
  std::vector<double> d(n, 0.0);
  if (n < 2) return d;
  d[0] = (x[1] - x[0]) / dt;
  d[n - 1] = (x[n - 1] - x[n - 2]) / dt;
  for (std::size_t k = 1; k + 1 < n; ++k)
    d[k] = (x[k + 1] - x[k - 1]) / (2 * dt);
  return d;
}

std::vector<double> butterworth_filtfilt(std::span<const double> x, double rate_hz,
                                         double cutoff_hz) {
  if (!(cutoff_hz > 0.0 && cutoff_hz < 0.5 * rate_hz))
    throw std::invalid_argument("cutoff_hz: must be in (0, rate/2)");
  const Biquad f = butterworth_lowpass(rate_hz, cutoff_hz);
  const std::size_t n = x.size();
  const std::size_t pad = std::min<std::size_t>(9, n - 1);  // 3·(filter order + 1)
  // Odd extension about the end points keeps the signal's slope through the edges.
  std::vector<double> ext;
  ext.reserve(n + 2 * pad);
  for (std::size_t k = pad; k >= 1; --k)
    ext.push_back(2 * x[0] - x[k]);
  ext.insert(ext.end(), x.begin(), x.end());
  for (std::size_t k = 1; k <= pad; ++k)
    ext.push_back(2 * x[n - 1] - x[n - 1 - k]);
  filter_in_place(f, ext);
  std::reverse(ext.begin(), ext.end());
  filter_in_place(f, ext);
  std::reverse(ext.begin(), ext.end());
  return {ext.begin() + static_cast<std::ptrdiff_t>(pad),
          ext.begin() + static_cast<std::ptrdiff_t>(pad + n)};
}

MotionSeries from_measured_angle(std::span<const double> angle_rad, double t0_s, double rate_hz,
                                 double cutoff_hz) {
  if (angle_rad.size() < 8) throw std::invalid_argument("samples: need at least 8");
  MotionSeries s;
  s.t0_s = t0_s;
  s.dt_s = 1.0 / rate_hz;
  s.angle = butterworth_filtfilt(angle_rad, rate_hz, cutoff_hz);
  s.omega = differentiate(s.angle, s.dt_s);
  s.accel = differentiate(s.omega, s.dt_s);
  s.jerk = differentiate(s.accel, s.dt_s);
  return s;
}

}  // namespace ankle::core
