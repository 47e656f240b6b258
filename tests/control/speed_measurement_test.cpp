// The measured speed under the host's timing (docs/safety.md, `speed_exceeded`): a loaded
// machine runs some cycles late and some of the drives' answers miss their cycle. The speed the
// supervisor watches must be the foot's, not an artefact of when the host read the positions:
// a 3 °/s assessment under such timing never trips the 6 °/s assessment limit, while a real
// over-speed still does.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "engine_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

sim::SimConfig stiff_patient() {
  sim::SimConfig c;
  c.patient.end_of_range.plantarflexion_rad = 18.0 * kDeg;
  c.patient.end_of_range.dorsiflexion_rad = 10.0 * kDeg;
  return c;
}

class SpeedMeasurementTest : public EngineTest,
                             public ::testing::WithParamInterface<std::uint64_t> {
 protected:
  SpeedMeasurementTest() : EngineTest({}, stiff_patient()) {}

  /// One cycle as a loaded host runs it: `late_s` after its time on the 2 ms grid, and the
  /// device's answers to it held back to the next cycle when `answer_missed`.
  void jittery_cycle(double late_s, bool answer_missed) {
    grid_s_ += kCycle;
    const double t = grid_s_ + late_s;
    rig_.advance(t - rig_.now_s());
    engine_.cycle(t);
    if (!answer_missed) rig_.step_device();
    drain();
  }
  /// Runs the loaded host's cycles until `state` or `timeout_s`; the pattern is seeded.
  bool run_jittery_until(SessionState state, double timeout_s, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int missed_in_a_row = 0;
    for (double t = 0; t < timeout_s; t += kCycle) {
      // One cycle in five late by up to 0.95 of a period; one answer in four misses its cycle,
      // at most two in a row (a third is a load cell gone quiet: force_missing, a hazard of
      // its own).
      const double late = u(rng) < 0.2 ? 0.95 * kCycle * u(rng) : 0.0;
      const bool miss =
          missed_in_a_row + 1 < static_cast<int>(safety::kForceMissingCycles) && u(rng) < 0.25;
      missed_in_a_row = miss ? missed_in_a_row + 1 : 0;
      jittery_cycle(late, miss);
      if (last_.state == state) return true;
    }
    return false;
  }
  [[nodiscard]] std::string hazards() const {
    std::string out;
    for (const safety::SafetyEvent& e : safety_)
      out += std::string(safety::to_string(e.kind)) + " ";
    return out;
  }
  [[nodiscard]] double max_measured_speed() const {
    double v = 0;
    for (const TelemetrySample& s : samples_)
      for (const double r : s.measured_rate_rad_s)
        v = std::max(v, std::abs(r));
    return v;
  }
  double grid_s_ = 0.0;
};

TEST_P(SpeedMeasurementTest, ASlowAssessmentUnderLateCyclesAndMissedAnswersIsNotASpeedTrip) {
  core::AssessmentSpec spec;
  spec.torque_threshold_nm = 10.0;
  spec.speed_rad_s = 3.0 * kDeg;
  const core::Assessment assessment(spec, core::default_rom_limits(), 0.5 * kDeg);
  safety::SafetyLimits limits;
  limits.assessment_torque_nm = assessment.torque_bound_nm();
  make_ready();
  samples_.clear();
  ASSERT_EQ(send(CommandKind::load, nullptr, limits, &assessment), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  grid_s_ = rig_.now_s();
  EXPECT_TRUE(run_jittery_until(SessionState::completed, assessment.max_duration_s(), GetParam()))
      << hazards();
  EXPECT_FALSE(has_event(safety::Hazard::speed_exceeded))
      << "measured " << max_measured_speed() / kDeg << " deg/s in a 3 deg/s assessment";
  // The foot's speed, within what the servo's own following adds, not twice it.
  EXPECT_LT(max_measured_speed(), 4.5 * kDeg);
}

TEST_P(SpeedMeasurementTest, UnderTheSameTimingTheMeasuredSpeedIsTheFootsOwn) {
  // What the supervisor compares with its limit must be the real speed: a plan at 8 deg/s
  // measures about 8 deg/s, not less (a blind measurement) and not much more, so that a
  // patient's limit of 11 deg/s is not tripped by the host's timing (positions differenced over
  // the loop's cycle times measured 12.6 deg/s here and stopped the session).
  make_ready();
  safety::SafetyLimits patient;
  patient.angular_speed_rad_s = 11.0 * kDeg;
  const core::Plan plan(short_plan());
  ASSERT_EQ(send(CommandKind::load, &plan, patient), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  grid_s_ = rig_.now_s();
  samples_.clear();
  EXPECT_TRUE(run_jittery_until(SessionState::completed, 30.0, GetParam())) << hazards();
  EXPECT_FALSE(has_event(safety::Hazard::speed_exceeded))
      << "measured " << max_measured_speed() / kDeg << " deg/s in an 8 deg/s plan";
  EXPECT_GT(max_measured_speed(), 0.85 * 8.0 * kDeg);
  EXPECT_LT(max_measured_speed(), 1.25 * 8.0 * kDeg);
}

class HostStalls : public EngineTest {
 protected:
  HostStalls() : EngineTest({}, stiff_patient()) {}
};

TEST_F(HostStalls, AStalledHostRestartsThePlanFromRestInsteadOfStepping) {
  // The whole host stalls for 60-100 ms now and then (a loaded 2-core VM stalls even a SCHED_FIFO
  // thread up to 99 ms): the simulator, stepped from the loop's thread, stops with it and its
  // drives hold their last target through the gap, as a CSP drive does. Going on at the plan's
  // speed after it was a step of speed the position loop overshot by 60 %: an 8 deg/s plan
  // measured 13 deg/s, past a patient's 11. After each stall the plan starts again from rest
  // along its pause ramp: no hazard, the foot never much faster than the plan, and it ends.
  make_ready();
  safety::SafetyLimits patient;
  patient.angular_speed_rad_s = 11.0 * kDeg;
  const core::Plan plan(short_plan(4));
  ASSERT_EQ(send(CommandKind::load, &plan, patient), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  samples_.clear();
  const double started_s = rig_.now_s();
  double max_speed = 0.0;
  int stalls = 0;
  for (double until = rig_.now_s() + 120.0; rig_.now_s() < until;) {
    const bool stall = std::fmod(rig_.now_s(), 2.5) < kCycle;
    const double dt = stall ? 0.060 + 0.010 * (stalls++ % 5) : kCycle;
    const double now = rig_.advance(dt);
    engine_.cycle(now);
    rig_.step_device();
    drain();
    for (const TelemetrySample& s : samples_) {
      for (const double r : s.measured_rate_rad_s)
        max_speed = std::max(max_speed, std::abs(r));
    }
    samples_.clear();
    if (is_terminal(last_.state)) break;
  }
  EXPECT_EQ(last_.state, SessionState::completed);
  EXPECT_GE(stalls, 5);
  EXPECT_LT(last_.t_s - started_s, plan.duration_s() + stalls * 1.5)
      << "the restarts took too long";
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart)
        << safety::to_string(e.kind) << " at " << e.t_s << ": " << e.value << " of " << e.limit
        << " (cycle " << e.inputs.cycle_s << " s, leg " << int{e.leg} << ")";
  EXPECT_LT(max_speed, 1.25 * 8.0 * kDeg) << max_speed / kDeg << " deg/s";
}

INSTANTIATE_TEST_SUITE_P(Seeds, SpeedMeasurementTest, ::testing::Values(1u, 2u, 3u, 4u));

}  // namespace
}  // namespace ankle::control::test_engine
