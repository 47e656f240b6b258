// The largest magnitude of a vector of measurements or commands, for the supervisor's bounds.
// Eigen's cwiseAbs().maxCoeff() keeps a NaN only in the first coefficient: a NaN about the second
// or third axis (a commanded acceleration, a measured rate) read as a small value and passed a
// bound it should have failed. Here any NaN is the answer, and `!(x <= limit)` fails closed on it.
#pragma once

#include <cmath>

#include "ankle/core/geometry.hpp"

namespace ankle::safety {

[[nodiscard]] inline double largest_magnitude(const core::Vec3& v) noexcept {
  double worst = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double a = std::abs(v[i]);
    if (std::isnan(a)) return a;
    if (a > worst) worst = a;
  }
  return worst;
}

/// The larger of two magnitudes, NaN when either is (std::max drops a NaN second argument).
[[nodiscard]] inline double larger(double a, double b) noexcept {
  return std::isnan(a) || std::isnan(b) ? std::nan("") : (a < b ? b : a);
}

}  // namespace ankle::safety
