// The range-of-motion assessment's motion against a model ankle: where it stops, why, how fast it
// moves, and that it comes back to neutral. The device's own closed loop (CAN, servo, load
// cells) is tested in tests/control/assessment_engine_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "ankle/core/assessment.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::core {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr double kDt = 0.002;

/// A model ankle: linear in mid-range, exponential towards its per-direction ends.
struct ModelAnkle {
  double stiffness_nm_rad = 8.0;
  double end_positive_rad = 20.0 * kDeg, end_negative_rad = 12.0 * kDeg;
  double end_torque_nm = 10.0, width_rad = 0.5 * kDeg;
  double offset_nm = 0.0;  ///< a constant load (the foot's weight) the tare removes
  /// The torque the device holds against the ankle at angle q.
  [[nodiscard]] double held_torque_nm(double q) const {
    const double end = q >= 0 ? end_positive_rad : end_negative_rad;
    const double rise = std::exp((std::abs(q) - end) / width_rad) - std::exp(-end / width_rad);
    return offset_nm + std::copysign(stiffness_nm_rad * std::abs(q) + end_torque_nm * rise, q);
  }
  /// Where the resistance (less the offset) first reaches `threshold` in direction `sign`.
  [[nodiscard]] double threshold_angle_rad(double threshold, int sign) const {
    double lo = 0.0, hi = 80.0 * kDeg;
    for (int i = 0; i < 100; ++i) {
      const double mid = (lo + hi) / 2;
      (sign * (held_torque_nm(sign * mid) - offset_nm) >= threshold ? hi : lo) = mid;
    }
    return hi;
  }
};

struct AssessmentRun {
  std::vector<DirectionResult> results;
  double max_speed = 0.0, max_accel = 0.0, max_reach_positive = 0.0, max_reach_negative = 0.0;
  double final_angle = 1.0, final_rate = 1.0, duration_s = 0.0;
  bool done = false;
};

/// Runs `a` against `ankle` with perfect tracking (measured = commanded).
AssessmentRun run(const Assessment& a, const ModelAnkle& ankle, double max_s = 200.0) {
  AssessmentMotion motion(a);
  AssessmentRun r;
  double angle = 0.0;
  for (double t = 0; t < max_s && !motion.done(); t += kDt) {
    const auto out = motion.step({kDt, angle, ankle.held_torque_nm(angle)});
    angle = out.setpoint.angle;
    r.max_speed = std::max(r.max_speed, std::abs(out.setpoint.omega));
    r.max_accel = std::max(r.max_accel, std::abs(out.setpoint.accel));
    r.max_reach_positive = std::max(r.max_reach_positive, angle);
    r.max_reach_negative = std::max(r.max_reach_negative, -angle);
    if (out.direction_ended) r.results.push_back(out.result);
    r.final_angle = angle;
    r.final_rate = out.setpoint.omega;
    r.duration_s = t;
  }
  r.done = motion.done();
  return r;
}

AssessmentSpec spec(double threshold_nm = 8.0, double speed_deg_s = 3.0) {
  AssessmentSpec s;
  s.torque_threshold_nm = threshold_nm;
  s.speed_rad_s = speed_deg_s * kDeg;
  return s;
}

TEST(Assessment, FindsEachDirectionsEndOfRangeWithinADegreeAndComesBack) {
  const ModelAnkle ankle;
  const Assessment a(spec(), default_rom_limits(), 0.5 * kDeg);
  const AssessmentRun r = run(a, ankle);
  ASSERT_TRUE(r.done);
  ASSERT_EQ(r.results.size(), 2U);
  EXPECT_EQ(r.results[0].sign, 1);
  EXPECT_EQ(r.results[1].sign, -1);
  EXPECT_EQ(r.results[0].stop, AssessmentStop::torque_threshold);
  EXPECT_EQ(r.results[1].stop, AssessmentStop::torque_threshold);
  EXPECT_NEAR(r.results[0].reached_rad, 20.0 * kDeg, 1.0 * kDeg);
  EXPECT_NEAR(r.results[1].reached_rad, 12.0 * kDeg, 1.0 * kDeg);
  // And precisely where the resistance crossed the threshold (three confirming cycles late).
  EXPECT_NEAR(r.results[0].reached_rad, ankle.threshold_angle_rad(8.0, 1), 0.02 * kDeg);
  EXPECT_NEAR(r.results[1].reached_rad, ankle.threshold_angle_rad(8.0, -1), 0.02 * kDeg);
  EXPECT_GE(r.results[0].resistance_nm, 8.0);
  EXPECT_LT(r.results[0].resistance_nm, 8.5);
  EXPECT_LE(r.max_speed, 3.0 * kDeg + 1e-12);
  EXPECT_LE(r.max_accel, kAssessmentStopAccelRadS2 + 1e-9);
  // The brake after the threshold carries it only a little further.
  EXPECT_LT(r.max_reach_positive - r.results[0].reached_rad, 0.2 * kDeg);
  EXPECT_NEAR(r.final_angle, 0.0, 1e-12);
  EXPECT_NEAR(r.final_rate, 0.0, 1e-12);
  EXPECT_LE(r.duration_s, a.max_duration_s());
}

TEST(Assessment, ALooseAnkleStopsAtTheRangeEndNeverBeyond) {
  ModelAnkle loose;
  loose.end_positive_rad = loose.end_negative_rad = 60.0 * kDeg;
  AssessmentSpec s = spec();
  s.max_positive_rad = 15.0 * kDeg;  // the therapist's cap
  const Assessment a(s, default_rom_limits(), 0.5 * kDeg);
  EXPECT_NEAR(a.range_end_rad(1), 15.0 * kDeg, 1e-15);
  EXPECT_NEAR(a.range_end_rad(-1), 27.5 * kDeg, 1e-12) << "the device's ROM less the margin";
  const AssessmentRun r = run(a, loose);
  ASSERT_EQ(r.results.size(), 2U);
  EXPECT_EQ(r.results[0].stop, AssessmentStop::range_end);
  EXPECT_EQ(r.results[1].stop, AssessmentStop::range_end);
  EXPECT_LE(r.max_reach_positive, 15.0 * kDeg + 1e-9);
  EXPECT_GT(r.max_reach_positive, 14.9 * kDeg);
  EXPECT_LE(r.max_reach_negative, 27.5 * kDeg + 1e-9);
  EXPECT_NEAR(r.results[0].reached_rad, r.max_reach_positive, 1e-9);
}

TEST(Assessment, TheRestAtNeutralTaresAConstantLoad) {
  ModelAnkle heavy;
  heavy.offset_nm = 3.0;  // would reach an 8 N·m threshold much earlier in one direction
  const Assessment a(spec(), default_rom_limits(), 0.5 * kDeg);
  const AssessmentRun plain = run(a, ModelAnkle{}), tared = run(a, heavy);
  ASSERT_EQ(tared.results.size(), 2U);
  for (int i = 0; i < 2; ++i)
    EXPECT_NEAR(tared.results[i].reached_rad, plain.results[i].reached_rad, 1e-9);
}

TEST(Assessment, OneDirectionOnly) {
  AssessmentSpec s = spec();
  s.directions = AssessmentDirections::negative;
  const Assessment a(s, default_rom_limits(), 0.5 * kDeg);
  const AssessmentRun r = run(a, ModelAnkle{});
  ASSERT_EQ(r.results.size(), 1U);
  EXPECT_EQ(r.results[0].sign, -1);
  EXPECT_LT(r.max_reach_positive, 1e-12);
}

TEST(Assessment, ProgressTimeStandsStillWhilePaused) {
  const Assessment a(spec(), default_rom_limits(), 0.5 * kDeg);
  AssessmentMotion m(a);
  double angle = 0;
  for (int i = 0; i < 1500; ++i)
    angle = m.step({kDt, angle, 0.0}).setpoint.angle;
  ASSERT_EQ(m.phase(), AssessmentPhase::outward);
  for (int i = 0; i < 500; ++i) {
    const auto out = m.step({0.0, angle, 0.0});
    EXPECT_EQ(out.setpoint.angle, angle);
  }
}

TEST(Assessment, ValidationNamesTheFieldAndTheRange) {
  const auto refused = [](const AssessmentSpec& s) -> std::string {
    try {
      (void)Assessment(s, default_rom_limits(), 0.5 * kDeg);
    } catch (const PlanError& e) {
      return e.field() + " | " + e.what();
    }
    return "accepted";
  };
  EXPECT_NE(refused(spec(8.0, 3.5)).find("speed_deg_s"), std::string::npos);
  EXPECT_NE(refused(spec(8.0, 0.0)).find("speed_deg_s"), std::string::npos);
  EXPECT_NE(refused(spec(16.0)).find("between 1 and 15 N·m"), std::string::npos);
  EXPECT_NE(refused(spec(std::nan(""))).find("torque_threshold_nm"), std::string::npos);
  AssessmentSpec s = spec();
  s.max_negative_rad = 30.0 * kDeg;
  const std::string e = refused(s);
  EXPECT_NE(e.find("max_negative_deg"), std::string::npos) << e;
  EXPECT_NE(e.find("dorsiflexion"), std::string::npos) << e;
  EXPECT_NE(e.find("27.5°"), std::string::npos) << e;
  s.max_negative_rad = 27.5 * kDeg;
  EXPECT_EQ(refused(s), "accepted");
}

TEST(Assessment, StepDoesNotAllocate) {
  const Assessment a(spec(), default_rom_limits(), 0.5 * kDeg);
  AssessmentMotion m(a);
  const ModelAnkle ankle;
  double angle = 0;
  test::AllocationScope scope;
  while (!m.done())
    angle = m.step({kDt, angle, ankle.held_torque_nm(angle)}).setpoint.angle;
  EXPECT_EQ(scope.allocations(), 0U);
}

TEST(Assessment, SeededRandomAnklesAreFoundWhereTheirResistanceReachesTheThreshold) {
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> end(5.0, 26.0), threshold(2.0, 15.0), speed(0.5, 3.0),
      stiff(2.0, 20.0);
  for (int k = 0; k < 40; ++k) {
    ModelAnkle ankle;
    ankle.end_positive_rad = end(rng) * kDeg;
    ankle.end_negative_rad = end(rng) * kDeg;
    ankle.stiffness_nm_rad = stiff(rng);
    const Assessment a(spec(threshold(rng), speed(rng)), default_rom_limits(), 0.5 * kDeg);
    const AssessmentRun r = run(a, ankle);
    ASSERT_EQ(r.results.size(), 2U) << "ankle " << k;
    for (const DirectionResult& d : r.results) {
      const double expected = std::min(
          ankle.threshold_angle_rad(a.spec().torque_threshold_nm, d.sign), a.range_end_rad(d.sign));
      EXPECT_NEAR(d.reached_rad, expected, 0.05 * kDeg) << "ankle " << k << " sign " << d.sign;
      EXPECT_LE(d.reached_rad, a.range_end_rad(d.sign) + 1e-9);
    }
    EXPECT_LE(r.max_speed, a.spec().speed_rad_s + 1e-12);
    EXPECT_NEAR(r.final_angle, 0.0, 1e-12);
  }
}

}  // namespace
}  // namespace ankle::core
