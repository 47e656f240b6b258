#include "pause_ramp.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "ankle/core/units.hpp"

namespace ankle::control {
namespace {

/// s² and s'·L of a cosine ramp from s₀ to 1 (to 0 mirrors it), on a grid of s₀ and of the
/// ramp's phase φ: s = s₀ + (1 − s₀)(1 − cos φ)/2, s' = (1 − s₀)·π/(2L)·sin φ. Filled once at
/// start-up, so that sizing a ramp at plan load costs the loop no trigonometry.
struct RampGrid {
  static constexpr std::size_t kStarts = 21, kPhases = 41;
  std::array<double, kStarts * kPhases> s_squared{}, rate_times_len{};
  RampGrid() noexcept {
    for (std::size_t i = 0; i < kStarts; ++i) {
      const double s0 = static_cast<double>(i) / (kStarts - 1.0);
      for (std::size_t k = 0; k < kPhases; ++k) {
        const double phi = core::kPi * static_cast<double>(k) / (kPhases - 1.0);
        const double s = s0 + (1.0 - s0) * (1.0 - std::cos(phi)) / 2.0;
        const std::size_t n = i * kPhases + k;
        s_squared[n] = s * s;
        rate_times_len[n] = (1.0 - s0) * core::kPi / 2.0 * std::sin(phi);
      }
    }
  }
};
const RampGrid kRampGrid;

/// The largest |θ''| a pause or resume ramp of length L can command on a plan with peak
/// speed ω and peak acceleration α: the plan time advances at rate s, so the motion's
/// acceleration is s²·θ'' + s'·θ'. The worst case over the grid, with θ'' and θ' at their
/// peaks together (conservative).
double worst_ramp_accel(double alpha, double omega, double len_s) noexcept {
  double worst = 0.0;
  for (std::size_t n = 0; n < kRampGrid.s_squared.size(); ++n)
    worst = std::max(worst,
                     kRampGrid.s_squared[n] * alpha + kRampGrid.rate_times_len[n] / len_s * omega);
  return worst;
}

}  // namespace

double pause_ramp_length_s(double alpha, double omega, double budget, double start_len_s,
                           double max_len_s) noexcept {
  double len = start_len_s;
  while (len < max_len_s && worst_ramp_accel(alpha, omega, len) > budget)
    len *= 1.2;
  return std::min(len, max_len_s);
}

}  // namespace ankle::control
