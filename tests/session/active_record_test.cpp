// An active session's curves (one per contraction or stroke, each ending with the first sample
// past it, in the direction it belongs to), its summary per direction with the agonist/antagonist
// ratio, and the CSV's planned and measured columns for its samples.
#include "ankle/recording/active_record.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "ankle/core/units.hpp"
#include "ankle/recording/telemetry_csv.hpp"

namespace ankle::session {
namespace {

using core::ActivePhase;
using core::deg_to_rad;

constexpr double kRateHz = 500.0;

control::TelemetrySample sample(double t_s, ActivePhase phase, int index, int push_sign,
                                double angle_deg, double rate_deg_s, double torque_nm) {
  control::TelemetrySample s;
  s.t_s = s.plan_t_s = t_s;  // at the program's own pace
  s.active = true;
  s.active_phase = phase;
  s.active_index = index;
  s.push_sign = static_cast<std::int8_t>(push_sign);
  s.planned_pose_rad[0] = s.measured_pose_rad[0] = deg_to_rad(angle_deg);
  s.planned_rate_rad_s[0] = deg_to_rad(rate_deg_s);
  s.patient_torque_nm = torque_nm;
  s.state = control::SessionState::running;
  return s;
}

core::ActiveSpec isokinetic_spec() {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::isokinetic;
  spec.isokinetic.positive_rad = deg_to_rad(15.0);
  spec.isokinetic.negative_rad = deg_to_rad(10.0);
  spec.isokinetic.positive_stroke = core::Contraction::concentric;
  spec.isokinetic.negative_stroke = core::Contraction::eccentric;
  return spec;
}

/// Feeds one isokinetic repetition at 10 °/s (no ramps: the turn is one sample at rest): up from
/// −10° pushing up (concentric), down from +15° pushing up again (eccentric), the patient's
/// torque 20 N·m up and the torque reported in the direction asked, so +20 both ways.
std::vector<FinishedCurve> one_isokinetic_repetition(ActiveCurveRecorder& rec, double& t) {
  std::vector<FinishedCurve> out;
  const auto feed = [&](const control::TelemetrySample& s) {
    if (auto c = rec.add(s)) out.push_back(*c);
    t += 1.0 / kRateHz;
  };
  for (int k = 0; k < 50; ++k)
    feed(sample(t, ActivePhase::rest, 0, 0, -10.0, 0.0, 0.0));
  const double v = 10.0, step = v / kRateHz;
  feed(sample(t, ActivePhase::stroke, 0, 1, -10.0, 0.0, 20.0));  // at rest, its first sample
  for (double a = -10.0 + step; a < 15.0; a += step)
    feed(sample(t, ActivePhase::stroke, 0, 1, a, v, 20.0));
  feed(sample(t, ActivePhase::stroke, 0, 1, 15.0, 0.0, 20.0));  // the turn
  for (double a = 15.0 - step; a > -10.0; a -= step)
    feed(sample(t, ActivePhase::stroke, 0, 1, a, -v, 20.0));
  feed(sample(t, ActivePhase::rest, 1, 0, -10.0, 0.0, 0.0));
  return out;
}

TEST(ActiveCurveRecorder, GivesEachIsokineticStrokeItsTorqueAngleCurveInItsDirection) {
  ActiveCurveRecorder rec(isokinetic_spec());
  double t = 0.0;
  const std::vector<FinishedCurve> curves = one_isokinetic_repetition(rec, t);
  ASSERT_EQ(curves.size(), 2u);
  EXPECT_EQ(curves[0].index, 0);
  EXPECT_EQ(curves[0].sign, 1);
  EXPECT_EQ(curves[1].index, 0);
  EXPECT_EQ(curves[1].sign, -1);
  for (const FinishedCurve& c : curves) {
    // 25° of stroke, a point each 0.25°: about 100 of them, from one end to the other.
    EXPECT_GE(c.curve.size(), 95u);
    EXPECT_LE(c.curve.size(), 102u);
    EXPECT_DOUBLE_EQ(c.curve.front().t_s, 0.0);
    // The turn at +15° ends the stroke up: the stroke down starts one sample later.
    EXPECT_NEAR(c.curve.front().angle_deg, c.sign > 0 ? -10.0 : 15.0, 0.03);
    EXPECT_NEAR(c.curve.back().angle_deg, c.sign > 0 ? 15.0 : -10.0, 0.3);
    EXPECT_NEAR(c.curve.back().t_s, 2.5, 0.05);
    for (std::size_t i = 1; i < c.curve.size(); ++i) {
      EXPECT_GE(c.sign * (c.curve[i].angle_deg - c.curve[i - 1].angle_deg),
                ActiveCurveRecorder::kAngleStepDeg - 1e-9);
      EXPECT_DOUBLE_EQ(c.curve[i].torque_nm, 20.0);  // the push sign is +1 in both strokes
    }
  }
  EXPECT_FALSE(rec.finish()) << "nothing under way at rest";
}

TEST(ActiveCurveRecorder, GivesEachIsometricContractionItsTorqueTimeCurve) {
  core::ActiveSpec spec;  // isometric
  ActiveCurveRecorder rec(spec);
  std::vector<FinishedCurve> out;
  double t = 0.0;
  const auto contraction = [&](int index, int sign, double torque_nm) {
    for (int k = 0; k < 500; ++k, t += 1.0 / kRateHz)  // 1 s
      if (auto c = rec.add(sample(t, ActivePhase::contraction, index, sign, 5.0, 0.0,
                                  sign * torque_nm * k / 500.0)))
        out.push_back(*c);
  };
  contraction(0, 1, 30.0);
  contraction(0, -1, 10.0);  // straight after: a new direction ends the first curve
  EXPECT_EQ(out.size(), 1u);
  if (auto c = rec.add(sample(t, ActivePhase::rest, 1, 0, 5.0, 0.0, 0.0))) out.push_back(*c);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].sign, 1);
  EXPECT_EQ(out[1].sign, -1);
  for (const FinishedCurve& c : out) {
    ASSERT_EQ(c.curve.size(), 20u);  // 1 s, a point each 50 ms
    EXPECT_NEAR(c.curve[10].t_s, 0.5, 1e-9);
    EXPECT_NEAR(c.curve[10].angle_deg, 5.0, 1e-9);
    // Positive: pushing as asked, whichever way that is.
    EXPECT_NEAR(c.curve[10].torque_nm, (c.sign > 0 ? 30.0 : 10.0) * 0.5, 1e-9);
  }
}

// A curve's times are on the program's clock, as its result's duration_s: a contraction paused
// for 1 s half-way (the loop's time runs on, the program's stands still) is a 1 s curve with no
// point while held, so that its last point is never past the result's duration.
TEST(ActiveCurveRecorder, TimesACurveOnTheProgramsClockNotTheLoops) {
  core::ActiveSpec spec;  // isometric
  ActiveCurveRecorder rec(spec);
  double loop_t = 0.0, program_t = 0.0;
  std::optional<FinishedCurve> ended;
  const auto feed = [&](ActivePhase phase, double program_dt, double torque_nm) {
    control::TelemetrySample s = sample(loop_t, phase, 0, 1, 5.0, 0.0, torque_nm);
    s.plan_t_s = program_t;
    if (auto c = rec.add(s)) ended = c;
    loop_t += 1.0 / kRateHz;
    program_t += program_dt;
  };
  for (int k = 0; k < 250; ++k)
    feed(ActivePhase::contraction, 1.0 / kRateHz, 10.0);
  for (int k = 0; k < 500; ++k)
    feed(ActivePhase::contraction, 0.0, 30.0);  // paused: held for 1 s, pushing on
  for (int k = 0; k < 250; ++k)
    feed(ActivePhase::contraction, 1.0 / kRateHz, 10.0);
  feed(ActivePhase::rest, 0.0, 0.0);
  ASSERT_TRUE(ended);
  EXPECT_EQ(ended->curve.size(), 20u);  // 1 s of the program's time, a point each 50 ms
  EXPECT_NEAR(ended->curve.back().t_s, 0.95, 1e-6);
  // The held second is one instant of the program's: one point at most (the first held sample,
  // at the time the pause began).
  EXPECT_LE(std::count_if(ended->curve.begin(), ended->curve.end(),
                          [](const ActiveCurvePoint& p) { return p.torque_nm == 30.0; }),
            1);
}

TEST(ActiveCurveRecorder, HandsOverTheCurveASessionEndCutShort) {
  ActiveCurveRecorder rec(isokinetic_spec());
  for (int k = 0; k < 100; ++k)
    EXPECT_FALSE(
        rec.add(sample(k / kRateHz, ActivePhase::stroke, 2, 1, -10.0 + k * 0.02, 10.0, 5.0)));
  const auto c = rec.finish();
  ASSERT_TRUE(c);
  EXPECT_EQ(c->index, 2);
  EXPECT_EQ(c->sign, 1);
  EXPECT_FALSE(rec.finish());
}

core::ActiveResult result(int sign, double peak_nm, double work_j, bool at_limit = false) {
  core::ActiveResult r;
  r.kind = core::ActiveKind::isokinetic;
  r.sign = sign;
  r.peak_nm = peak_nm;
  r.work_j = work_j;
  r.at_device_limit = at_limit;
  return r;
}

TEST(ActiveSummary, TakesEachDirectionsBestPeakAndTheirRatio) {
  const ActiveSummary s = summarize_active({result(1, 30.0, 5.0), result(-1, 12.0, 2.0),
                                            result(1, 36.0, 6.0, true), result(-1, 15.0, 2.5)});
  EXPECT_EQ(s.positive.count, 2);
  EXPECT_DOUBLE_EQ(s.positive.best_peak_nm, 36.0);
  EXPECT_TRUE(s.positive.at_device_limit);
  EXPECT_DOUBLE_EQ(s.positive.work_j, 11.0);
  EXPECT_DOUBLE_EQ(s.negative.best_peak_nm, 15.0);
  EXPECT_FALSE(s.negative.at_device_limit);
  ASSERT_TRUE(s.agonist_antagonist_ratio);
  EXPECT_DOUBLE_EQ(*s.agonist_antagonist_ratio, 36.0 / 15.0);
}

TEST(ActiveSummary, GivesNoRatioForOneDirectionOrARelaxedPatient) {
  EXPECT_FALSE(summarize_active({result(1, 30.0, 5.0)}).agonist_antagonist_ratio);
  EXPECT_FALSE(
      summarize_active({result(1, 30.0, 5.0), result(-1, 0.4, 0.0)}).agonist_antagonist_ratio);
  EXPECT_FALSE(summarize_active({}).agonist_antagonist_ratio);
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');)
    out.push_back(f);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

TEST(TelemetryCsv, AnActiveSessionHasItsPlannedAndMeasuredColumns) {
  std::vector<TelemetryRow> rows;
  control::TelemetrySample before;  // a sample before the program's first
  before.state = control::SessionState::running;
  rows.push_back(recorded_row(before, 0, 0.0));
  control::TelemetrySample s = sample(1.0, ActivePhase::stroke, 0, -1, 4.0, 15.0, -12.5);
  s.measured_pose_rad[0] = deg_to_rad(3.9);
  rows.push_back(recorded_row(s, 0, 0.0));
  std::stringstream csv(telemetry_csv(rows, 50.0));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, std::string(kTelemetryCsvHeader) + "," + kActiveCsvColumns);
  std::getline(csv, line);
  const std::vector<std::string> outside = fields(line);
  ASSERT_EQ(outside.size(), 19u);
  EXPECT_EQ(outside[14], "");  // patient_torque_nm
  EXPECT_EQ(outside[16], "");  // phase
  EXPECT_EQ(outside[18], "");  // planned_speed_deg_s
  std::getline(csv, line);
  const std::vector<std::string> in = fields(line);
  ASSERT_EQ(in.size(), 19u);
  EXPECT_NEAR(std::stod(in[1]), 4.0, 1e-6);     // planned_angle_deg
  EXPECT_NEAR(std::stod(in[2]), 3.9, 1e-6);     // measured_angle_deg
  EXPECT_NEAR(std::stod(in[14]), -12.5, 1e-9);  // patient_torque_nm: the patient's sign
  EXPECT_EQ(in[16], "stroke");
  EXPECT_EQ(in[17], "-1");
  EXPECT_NEAR(std::stod(in[18]), 15.0, 1e-6);  // planned_speed_deg_s
}

TEST(TelemetryCsv, AnIsotonicRowHasTheSetResistanceBesideThePatientsTorque) {
  control::TelemetrySample s = sample(1.0, ActivePhase::interactive, 0, 1, 2.0, 2.0, 7.5);
  s.resisting = true;
  s.resistance_nm = 5.0;
  control::TelemetrySample other = s;  // isometric, isokinetic: no resistance is set
  other.resisting = false;
  std::stringstream csv(
      telemetry_csv({recorded_row(s, 0, 0.0), recorded_row(other, 0, 0.0)}, 50.0));
  std::string line;
  std::getline(csv, line);
  std::getline(csv, line);
  const std::vector<std::string> in = fields(line);
  ASSERT_EQ(in.size(), 19u);
  EXPECT_NEAR(std::stod(in[13]), 5.0, 1e-9);  // resistance_nm: the set resistance
  EXPECT_NEAR(std::stod(in[14]), 7.5, 1e-9);  // patient_torque_nm
  EXPECT_EQ(in[16], "interactive");
  std::getline(csv, line);
  EXPECT_EQ(fields(line)[13], "") << "no resistance outside an isotonic program";
}

TEST(TelemetryCsv, APassiveSessionKeepsItsColumns) {
  control::TelemetrySample s;
  std::stringstream csv(telemetry_csv({recorded_row(s, 0, 0.0)}, 50.0));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, kTelemetryCsvHeader);
}

}  // namespace
}  // namespace ankle::session
