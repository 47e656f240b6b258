// Reads measured samples in the `ankle-plan trajectory` CSV format (t_s and angle_deg
// columns are used; others are ignored) for `ankle-plan metrics --samples`.
#pragma once

#include <string>
#include <vector>

namespace ankle::tools {

struct MeasuredAngle {
  double t0_s = 0.0;
  double rate_hz = 0.0;
  std::vector<double> angle_rad;
};

/// Throws UsageError naming the file and line on a missing column, a bad number or
/// non-uniform sampling.
[[nodiscard]] MeasuredAngle read_samples_csv(const std::string& path);

}  // namespace ankle::tools
