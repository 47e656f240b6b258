// The admittance modes with a patient who pushes all the time (a 0.25 Hz sinusoid of 12 N·m)
// while the simulated device answers late now and then, as on a loaded machine (load 13-20: the
// simulator's thread is an ordinary one, kept off the CPU for a few cycles): the loop runs on
// time and finds no new feedback for 2 cycles (within force_missing's 3 and the 10 ms feedback
// time-out), then the drives' velocities of the whole gap at once; or the loop itself is 5-9 ms
// late, or 10-24 ms late with the simulator awake (its drives hold their last target meanwhile).
// Nothing the patient did is a hazard, so no safety event; a real runaway under the same late
// answers or stalls still stops (within 200 ms, as on time: admittance_safety_test.cpp).
#include <gtest/gtest.h>

#include <functional>

#include "active_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

class LateFeedback : public ActiveResults, public ::testing::WithParamInterface<core::ActiveKind> {
 protected:
  LateFeedback()
      : program_(admittance_spec(GetParam()), core::default_rom_limits(), 0.5 * kDeg,
                 1.0 / kCycle) {}
  /// Runs the program for `duration_s`, the device answering `late_cycles` cycles late every
  /// `every_s`: the loop's cycles meanwhile see its last frames only.
  void run_with_late_answers(double duration_s, int late_cycles, double every_s) {
    const double until = rig_.now_s() + duration_s;
    while (rig_.now_s() < until && !is_terminal(last_.state)) {
      for (int k = 0; k < late_cycles && !is_terminal(last_.state); ++k)
        one_cycle(false);
      run_program(every_s);
    }
  }
  /// Runs the program for `duration_s` with the loop late every `every_s` by 10, 11, ... 24 ms
  /// in turn, the device stepping every 1 ms meanwhile (its thread awake, no SYNC coming).
  void run_with_loop_stalls(double duration_s, double every_s) {
    const double until = rig_.now_s() + duration_s;
    for (int stall = 0; rig_.now_s() < until && !is_terminal(last_.state); ++stall) {
      for (int ms = 0; ms < 10 + stall % 15; ++ms) {
        rig_.advance(0.001);
        rig_.step_device();
      }
      run_program(every_s);
    }
  }
  /// A drive follows a wrong setpoint while the patient pushes and `run(duration_s, every_s)`
  /// makes the cycles late: the session still stops within 200 ms of it.
  void expect_a_runaway_stopped_within_200ms(const std::function<void(double, double)>& run) {
    push_sinusoid(rig_.device(), 12.0, 0.25);
    ASSERT_GT(until_interactive(program_), 0.0);
    run(0.5, 0.1);
    const double at = rig_.now_s();
    rig_.device().inject({sim::FaultKind::wrong_setpoint, 2, at});
    run(1.0, 0.05);
    ASSERT_EQ(last_.state, SessionState::aborted);
    const double stopped = first_runaway_stop_s();
    ASSERT_GT(stopped, 0.0);
    EXPECT_LE(stopped - at, 0.200);
  }
  [[nodiscard]] std::vector<safety::Hazard> hazards() const {
    std::vector<safety::Hazard> h;
    for (const safety::SafetyEvent& e : safety_)
      if (e.kind != safety::Hazard::restart) h.push_back(e.kind);
    return h;
  }
  core::ActiveProgram program_;
};

TEST_P(LateFeedback, APushingPatientWithTheDeviceAnsweringLateIsNoHazard) {
  push_sinusoid(rig_.device(), 12.0, 0.25);
  ASSERT_GT(until_interactive(program_), 0.0);
  run_with_late_answers(6.0, 2, 0.1);
  EXPECT_TRUE(hazards().empty()) << "a late answer stopped the patient's session";
  EXPECT_NE(last_.state, SessionState::aborted);
}

TEST_P(LateFeedback, ARunawayWithTheDeviceAnsweringLateStillStopsWithin200Ms) {
  expect_a_runaway_stopped_within_200ms(
      [this](double duration_s, double every_s) { run_with_late_answers(duration_s, 2, every_s); });
}

TEST_P(LateFeedback, APushingPatientWithTheLoopLateIsNoHazard) {
  push_sinusoid(rig_.device(), 12.0, 0.25);
  ASSERT_GT(until_interactive(program_), 0.0);
  for (int i = 0; i < 40 && !is_terminal(last_.state); ++i) {
    rig_.advance(0.004 + 0.001 * (i % 5));  // a late cycle: 5-9 ms
    rig_.step_device();
    run_program(0.1);
  }
  EXPECT_TRUE(hazards().empty()) << "a late cycle stopped the patient's session";
  EXPECT_NE(last_.state, SessionState::aborted);
}

/// The loop 10-24 ms late every 0.2 s (as under load: the FIFO loop's worst jitter was 14-25 ms
/// beside two busy loops), the simulator's thread awake meanwhile (it steps every 1 ms): the
/// drives hold their last target through the late cycles in real time, as the runaway check's
/// servo model has them. The simulator froze its drives instead (no motion between SYNCs for
/// up to 10 periods), the model's braking then rang against a foot that had not braked, and
/// isotonic stopped as a runaway (measured −24 °/s² against the model's +73; before the
/// simulator's fix).
TEST_P(LateFeedback, APushingPatientWithTheLoopStallingWhileTheDrivesRunOnIsNoHazard) {
  push_sinusoid(rig_.device(), 12.0, 0.25);
  ASSERT_GT(until_interactive(program_), 0.0);
  run_with_loop_stalls(6.0, 0.2);
  EXPECT_TRUE(hazards().empty()) << "a late cycle stopped the patient's session";
  EXPECT_NE(last_.state, SessionState::aborted);
}

TEST_P(LateFeedback, ARunawayWithTheLoopStallingStillStopsWithin200Ms) {
  expect_a_runaway_stopped_within_200ms(
      [this](double duration_s, double every_s) { run_with_loop_stalls(duration_s, every_s); });
}

INSTANTIATE_TEST_SUITE_P(Modes, LateFeedback, admittance_kinds(), kind_name);

}  // namespace
}  // namespace ankle::control::test_engine
