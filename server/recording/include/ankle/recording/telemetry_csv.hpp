// The telemetry CSV of a session (docs/api.md): the columns of `ankle-plan trajectory`
// for the measured motion (angle from forward kinematics; speed, acceleration and jerk by the
// filter and central differences of docs/planning.md), then the leg forces and the session state.
// Written by `ankled run --telemetry-csv` and served as /sessions/{id}/telemetry.csv. Not
// real-time.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace ankle::session {

struct CsvRow {
  double t_s = 0.0;
  double angle_rad = 0.0;  ///< measured, on the plan's axis
  std::array<double, 3> displacement_m{}, force_n{};
  std::string state;
};

inline constexpr const char* kTelemetryCsvHeader =
    "t_s,angle_deg,omega_deg_s,accel_deg_s2,jerk_deg_s3,d1_mm,d2_mm,d3_mm,f1_n,f2_n,f3_n,state";

/// The whole CSV, header first. Rows evenly spaced at `rate_hz` (≥ 21 Hz for the 10 Hz
/// filter; below that, or with fewer than 8 rows, the derivatives are left at 0).
[[nodiscard]] std::string telemetry_csv(const std::vector<CsvRow>& rows, double rate_hz);

}  // namespace ankle::session
