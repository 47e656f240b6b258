#include "ankle/core/profile.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "ankle/core/units.hpp"

namespace ankle::core {
namespace {

constexpr std::array<std::string_view, 5> kNames = {"trapezoid", "blended", "sine", "scurve",
                                                    "minjerk"};
// S-curve jerk phase as a fraction of the ramp: acceleration is constant for the middle half.
constexpr double kJerkFraction = 0.25;

// A speed ramp from 0 to 1 over u ∈ [0, 1]: s(u), s'(u), s''(u) and S(u) = ∫₀ᵘ s. Every
// ramp is point-symmetric (s(u) = 1 − s(1 − u)), so its area is 1/2 and θ = ω_m(T_e/2 − T_1)
// holds for all of them.
struct Ramp {
  double s, ds, dds, integral;
};

Ramp scurve_first_half(double u) noexcept {
  constexpr double r = kJerkFraction;
  constexpr double k = 1.0 / (2.0 * r * (1.0 - r));
  if (u <= r) return {k * u * u, 2 * k * u, 2 * k, k * u * u * u / 3.0};
  const double s_r_integral = k * r * r * r / 3.0;
  return {(u - r / 2) / (1 - r), 1 / (1 - r), 0.0,
          s_r_integral + ((u * u - r * r) / 2 - r * (u - r) / 2) / (1 - r)};
}

Ramp ramp(ProfileKind kind, double u) noexcept {
  switch (kind) {
    case ProfileKind::trapezoid:
      return {u, 1.0, 0.0, 0.5 * u * u};
    case ProfileKind::blended:
      return {0.5 * (1 - std::cos(kPi * u)), 0.5 * kPi * std::sin(kPi * u),
              0.5 * kPi * kPi * std::cos(kPi * u), 0.5 * (u - std::sin(kPi * u) / kPi)};
    case ProfileKind::scurve: {
      if (u <= 0.5) return scurve_first_half(u);
      const Ramp m = scurve_first_half(1 - u);
      return {1 - m.s, m.ds, -m.dds, u - 0.5 + m.integral};
    }
    default:
      return {};
  }
}

// The rise: from rest at 0 to rest at θ over D = T_e/2.
MotionState rise(const Excursion& e, double tau) noexcept {
  const double d = 0.5 * e.motion_duration_s();
  const double theta = e.amplitude_rad;
  const double w = e.omega_max_rad_s;
  switch (e.kind) {
    case ProfileKind::sine: {
      const double k = kPi / (2 * d);  // θ·sin(πτ/T_e)
      return {theta * std::sin(k * tau), theta * k * std::cos(k * tau),
              -theta * k * k * std::sin(k * tau), -theta * k * k * k * std::cos(k * tau)};
    }
    case ProfileKind::minjerk: {
      const double x = tau / d, x2 = x * x, x3 = x2 * x;
      return {theta * (10 * x3 - 15 * x3 * x + 6 * x3 * x2),
              theta / d * (30 * x2 - 60 * x3 + 30 * x3 * x),
              theta / (d * d) * (60 * x - 180 * x2 + 120 * x3),
              theta / (d * d * d) * (60 - 360 * x + 360 * x2)};
    }
    default:
      break;
  }
  const double t1 = e.ramp_s;
  if (tau < t1) {
    const Ramp r = ramp(e.kind, tau / t1);
    return {w * t1 * r.integral, w * r.s, w * r.ds / t1, w * r.dds / (t1 * t1)};
  }
  if (tau < d - t1) return {w * (0.5 * t1 + (tau - t1)), w, 0.0, 0.0};
  const Ramp r = ramp(e.kind, (d - tau) / t1);  // mirrored ramp down to rest at D
  return {theta - w * t1 * r.integral, w * r.s, -w * r.ds / t1, w * r.dds / (t1 * t1)};
}

}  // namespace

std::string_view to_string(ProfileKind kind) noexcept {
  return kNames[static_cast<std::size_t>(kind)];
}

std::optional<ProfileKind> profile_from_string(std::string_view name) noexcept {
  const auto it = std::find(kNames.begin(), kNames.end(), name);
  if (it == kNames.end()) return std::nullopt;
  return static_cast<ProfileKind>(it - kNames.begin());
}

double Excursion::motion_duration_s() const noexcept {
  if (kind == ProfileKind::sine) return kPi * amplitude_rad / omega_max_rad_s;
  return 2.0 * (amplitude_rad / omega_max_rad_s + ramp_s);
}

MotionState Excursion::evaluate(double tau_s) const noexcept {
  const double d = 0.5 * motion_duration_s();
  const double tau = std::clamp(tau_s, 0.0, duration_s());
  if (tau <= d) return rise(*this, tau);
  if (tau < d + hold_s) return {amplitude_rad, 0.0, 0.0, 0.0};
  // Return: mirror of the rise about the peak.
  const MotionState m = rise(*this, std::max(0.0, 2 * d - (tau - hold_s)));
  return {m.angle, -m.omega, m.accel, -m.jerk};
}

}  // namespace ankle::core
