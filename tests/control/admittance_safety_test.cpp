// The supervisor's checks injected on the simulated device in each admittance mode (isotonic,
// assist-as-needed, active ROM; docs/safety.md "Active programs"): a drive following a wrong
// setpoint (a runaway) quick-stops within 200 ms and the same push without it is no runaway, a
// load cell stuck mid-push stops
// once its leg has moved, the e-stop stops in the next cycle, and a patient who pushes hard then
// lets go is stopped by the admittance at its walls without a false alarm.
#include <gtest/gtest.h>

#include "active_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

class AdmittanceSafety : public ActiveResults,
                         public ::testing::WithParamInterface<core::ActiveKind> {
 protected:
  AdmittanceSafety()
      : program_(admittance_spec(GetParam()), core::default_rom_limits(), 0.5 * kDeg,
                 1.0 / kCycle) {}
  double until_interactive() { return ActiveResults::until_interactive(program_); }
  [[nodiscard]] double first_event_s(safety::Hazard h) const {
    for (const safety::SafetyEvent& e : safety_)
      if (e.kind == h) return e.t_s;
    return -1.0;
  }
  core::ActiveProgram program_;
};

TEST_P(AdmittanceSafety, ADriveFollowingAWrongSetpointQuickStopsWithin200Ms) {
  const double t0 = until_interactive();
  ASSERT_GT(t0, 0.0);
  push_ramp(5.0, t0, 0.3);  // the patient moves the foot
  run_program(0.6);
  const double at = rig_.now_s();
  rig_.device().inject({sim::FaultKind::wrong_setpoint, 2, at});
  run_program(1.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  // The first stop: a runaway, or the speed or tracking bound the drift passes first. In the
  // admittance modes the drift's leg forces move the admittance along with it, which hides
  // part of it from the runaway check: measured 166 ms in isotonic, 3 ms faster elsewhere
  // (docs/safety.md).
  const double stopped = first_runaway_stop_s();
  ASSERT_GT(stopped, 0.0) << "stopped as a runaway, too fast or off track";
  EXPECT_LE(stopped - at, 0.200);
  for (const safety::SafetyEvent& e : safety_)
    if (e.kind != safety::Hazard::restart) EXPECT_GT(e.t_s, at) << "nothing before the fault";
}

TEST_P(AdmittanceSafety, TheSamePushWithNoFaultIsNoRunaway) {
  // The run above without its fault. The servo rings at 3 Hz (ζ 0.15) when the admittance's
  // acceleration turns: modelled as a 20 ms lag, the runaway check stopped assist-as-needed
  // here, 1.6 s in, in the very cycle the fault above was injected (and so hid the fault's
  // own latency there).
  const double t0 = until_interactive();
  ASSERT_GT(t0, 0.0);
  push_ramp(5.0, t0, 0.3);
  run_program(2.0);
  EXPECT_EQ(last_.state, SessionState::running);
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart) << safety::to_string(e.kind) << " at " << e.t_s;
}

TEST_P(AdmittanceSafety, ALoadCellStuckMidPushStopsOnceTheLegMoves) {
  const double t0 = until_interactive();
  push_ramp(8.0, t0, 0.3);
  run_program(0.5);
  const double at = rig_.now_s();
  rig_.device().inject({sim::FaultKind::load_stuck, 2, at});
  run_program(4.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  const double stuck = first_event_s(safety::Hazard::load_cell_stuck);
  ASSERT_GT(stuck, 0.0);
  EXPECT_LE(stuck - at, 0.25 + 0.3) << "its 0.25 s window once the leg moved 2 mm";
}

TEST_P(AdmittanceSafety, EStopStopsInTheNextCycle) {
  const double t0 = until_interactive();
  push_ramp(5.0, t0, 0.3);
  run_program(0.5);
  engine_.request_estop();
  run_program(2 * kCycle);
  EXPECT_EQ(last_.state, SessionState::aborted);
  EXPECT_GT(first_event_s(safety::Hazard::estop), 0.0);
}

TEST_P(AdmittanceSafety, APatientWhoPushesHardThenLetsGoIsHeldAtTheWallsWithoutAFalseStop) {
  const double t0 = until_interactive();
  std::array<sim::EffortScript, 3> e{};
  e[0].kind = sim::EffortKind::contractions;
  e[0].torque_nm = 40.0;  // hard, then nothing
  e[0].start_s = t0;
  e[0].on_s = 1.5;
  e[0].off_s = 1.5;
  e[0].rise_s = 0.3;  // a cosine rise peaking at 210 N·m/s: below the spasm check's 300
  e[0].per_direction = 1;
  rig_.device().set_patient_effort(e);
  run_program(3.5);
  EXPECT_NE(last_.state, SessionState::aborted);
  for (const safety::SafetyEvent& ev : safety_)
    EXPECT_EQ(ev.kind, safety::Hazard::restart) << safety::to_string(ev.kind);
  const core::AdmittanceParameters& a = program_.admittance();
  for (const TelemetrySample& s : samples_) {
    EXPECT_LE(s.measured_pose_rad[0], a.wall_positive_rad + 0.5 * kDeg);
    EXPECT_GE(s.measured_pose_rad[0], a.wall_negative_rad - 0.5 * kDeg);
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, AdmittanceSafety, admittance_kinds(), kind_name);

}  // namespace
}  // namespace ankle::control::test_engine
