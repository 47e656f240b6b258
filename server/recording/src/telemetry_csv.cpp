#include "ankle/recording/telemetry_csv.hpp"

#include <cstdio>

#include "ankle/core/motion_series.hpp"
#include "ankle/core/units.hpp"

namespace ankle::session {

std::string telemetry_csv(const std::vector<CsvRow>& rows, double rate_hz) {
  std::string out = std::string(kTelemetryCsvHeader) + "\n";
  std::vector<double> angle;
  angle.reserve(rows.size());
  for (const CsvRow& r : rows)
    angle.push_back(r.angle_rad);
  core::MotionSeries m;
  if (angle.size() >= 8 && rate_hz > 2.0 * 10.0)
    m = core::from_measured_angle(angle, rows.front().t_s, rate_hz, 10.0);
  constexpr double deg = 180.0 / core::kPi;
  char line[320];
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const CsvRow& r = rows[k];
    const bool has = k < m.size();
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.6f,%.6f,%.6f,%.3f,%.3f,%.3f,%s\n",
                  r.t_s, r.angle_rad * deg, has ? m.omega[k] * deg : 0.0,
                  has ? m.accel[k] * deg : 0.0, has ? m.jerk[k] * deg : 0.0,
                  r.displacement_m[0] * 1e3, r.displacement_m[1] * 1e3, r.displacement_m[2] * 1e3,
                  r.force_n[0], r.force_n[1], r.force_n[2], r.state.c_str());
    out += line;
  }
  return out;
}

}  // namespace ankle::session
