// The telemetry CSV of a recorded session: rows written in the recording's units as they are,
// the measured angle's derivatives in degrees per second (…), and the loop sample's one
// conversion into a row.
#include "ankle/recording/telemetry_csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "ankle/core/units.hpp"

namespace ankle::session {
namespace {

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');)
    out.push_back(f);
  return out;
}

TEST(TelemetryCsv, WritesTheRecordedUnitsAndDerivesTheAngleInDegrees) {
  constexpr double kRateHz = 50.0;
  constexpr double kAmplitudeDeg = 10.0, kOmegaRadS = 2.0 * core::kPi * 0.25;  // 0.25 Hz
  std::vector<TelemetryRow> rows;
  for (int k = 0; k < 400; ++k) {
    TelemetryRow r;
    r.t_s = k / kRateHz;
    r.measured_deg = kAmplitudeDeg * std::sin(kOmegaRadS * r.t_s);
    r.d_mm = {1.5, -2.25, 3.0};
    r.f_n = {10.0, 20.0, 30.0};
    r.state = "running";
    rows.push_back(r);
  }
  std::stringstream csv(telemetry_csv(rows, kRateHz));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, kTelemetryCsvHeader);
  std::vector<std::vector<std::string>> lines;
  while (std::getline(csv, line))
    lines.push_back(fields(line));
  ASSERT_EQ(lines.size(), rows.size());
  const auto& mid = lines[200];  // t = 4 s, away from the filter's ends
  ASSERT_EQ(mid.size(), 12u);
  const double t = 4.0;
  EXPECT_NEAR(std::stod(mid[1]), kAmplitudeDeg * std::sin(kOmegaRadS * t), 1e-6);
  // ω in °/s: the derivative of the angle in degrees, not 57.3 times it.
  EXPECT_NEAR(std::stod(mid[2]), kAmplitudeDeg * kOmegaRadS * std::cos(kOmegaRadS * t), 0.2);
  EXPECT_DOUBLE_EQ(std::stod(mid[5]), 1.5);
  EXPECT_DOUBLE_EQ(std::stod(mid[6]), -2.25);
  EXPECT_DOUBLE_EQ(std::stod(mid[10]), 30.0);
  EXPECT_EQ(mid[11], "running");
}

TEST(TelemetryCsv, ALoopSampleBecomesARowOnItsAxisInDegreesAndMillimetres) {
  control::TelemetrySample s;
  s.t_s = 12.5;
  s.planned_pose_rad = {0.0, core::deg_to_rad(5.0), 0.0};
  s.measured_pose_rad = {0.0, core::deg_to_rad(4.5), 0.0};
  s.actual_displacement_m = {0.001, 0.002, -0.003};
  s.force_n = {1.0, 2.0, 3.0};
  s.state = control::SessionState::running;
  const TelemetryRow r = recorded_row(s, 1, 10.0);
  EXPECT_DOUBLE_EQ(r.t_s, 2.5);
  EXPECT_NEAR(r.planned_deg, 5.0, 1e-12);
  EXPECT_NEAR(r.measured_deg, 4.5, 1e-12);
  EXPECT_NEAR(r.d_mm[2], -3.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.f_n[1], 2.0);
  EXPECT_EQ(r.state, "running");
}

}  // namespace
}  // namespace ankle::session
