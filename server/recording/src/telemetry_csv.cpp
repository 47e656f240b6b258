// The telemetry CSV (telemetry_csv.hpp): the measured angle's derivatives, then one line a row.
#include "ankle/recording/telemetry_csv.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ankle/core/motion_series.hpp"
#include "ankle/core/units.hpp"

namespace ankle::session {

TelemetryRow recorded_row(const control::TelemetrySample& s, int axis, double t0_s) {
  TelemetryRow row;
  row.t_s = s.t_s - t0_s;
  const auto a = static_cast<std::size_t>(axis);
  row.planned_deg = core::rad_to_deg(s.planned_pose_rad[a]);
  row.measured_deg = core::rad_to_deg(s.measured_pose_rad[a]);
  for (std::size_t i = 0; i < 3; ++i) {
    row.d_mm[i] = s.actual_displacement_m[i] * 1e3;
    row.f_n[i] = s.force_n[i];
  }
  row.torque_nm = s.torque_nm[a];
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  // An assessment's measured resistance, or the resistance an isotonic program is set to.
  row.resistance_nm = s.assessment_sign != 0 || s.resisting ? s.resistance_nm : kNone;
  row.patient_torque_nm = s.active ? s.patient_torque_nm : kNone;
  row.state = std::string(control::to_string(s.state));
  if (s.active) {
    row.active = true;
    row.phase = std::string(core::to_string(s.active_phase));
    // A sign (-1, 0, +1), not a character: the check's char-to-int warning does not apply.
    row.push_sign = s.push_sign;  // NOLINT(bugprone-signed-char-misuse)
    row.planned_rate_deg_s = core::rad_to_deg(s.planned_rate_rad_s[a]);
  }
  return row;
}

std::string telemetry_csv(const std::vector<TelemetryRow>& rows, double rate_hz) {
  const bool active = std::any_of(rows.begin(), rows.end(), [](const auto& r) { return r.active; });
  std::string out = std::string(kTelemetryCsvHeader);
  if (active) out += std::string(",") + kActiveCsvColumns;
  out += "\n";
  std::vector<double> angle_deg;
  angle_deg.reserve(rows.size());
  for (const TelemetryRow& r : rows)
    angle_deg.push_back(r.measured_deg);
  // The filter and the differences are linear: degrees in, degrees per second (…) out, so the
  // recorded angle needs no conversion back to radians.
  core::MotionSeries m;
  if (angle_deg.size() >= 8 && rate_hz > 2.0 * 10.0)
    m = core::from_measured_angle(angle_deg, rows.front().t_s, rate_hz, 10.0);
  // A torque not recorded is an empty cell, not a number a spreadsheet would average in.
  const auto torque = [](double v) {
    if (!std::isfinite(v)) return std::string();
    char cell[32];
    std::snprintf(cell, sizeof cell, "%.3f", v);
    return std::string(cell);
  };
  char line[320];
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const TelemetryRow& r = rows[k];
    const bool has = k < m.size();
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.6f,%.6f,%.6f,%.3f,%.3f,%.3f,",
                  r.t_s, r.planned_deg, r.measured_deg, has ? m.omega[k] : 0.0,
                  has ? m.accel[k] : 0.0, has ? m.jerk[k] : 0.0, r.d_mm[0], r.d_mm[1], r.d_mm[2],
                  r.f_n[0], r.f_n[1], r.f_n[2]);
    out += line;
    out += torque(r.torque_nm) + "," + torque(r.resistance_nm) + "," + torque(r.patient_torque_nm) +
           "," + r.state + "\n";
    if (active) {
      out.back() = ',';
      if (r.active)
        std::snprintf(line, sizeof line, "%s,%d,%.9g\n", r.phase.c_str(), r.push_sign,
                      r.planned_rate_deg_s);
      else
        std::snprintf(line, sizeof line, ",,\n");
      out += line;
    }
  }
  return out;
}

}  // namespace ankle::session
