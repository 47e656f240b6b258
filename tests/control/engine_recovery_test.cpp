// The session engine's faults and the way back from them, on the simulated device: the
// e-stop, a reset refused while the hazard persists, a drive fault cleared by the reset, a lost
// master's nodes started again, a rebooted node left alone, a late cycle that does not make
// the motion jump.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ankle/core/transfer.hpp"
#include "control/engine_fixture.hpp"

namespace ankle::control {
namespace {

using namespace test_engine;

TEST_F(EngineTest, EstopQuickStopsInTheNextCycleAndLatchesUntilReset) {
  make_ready();
  const core::Plan plan(short_plan());
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  run_for(0.5);
  engine_.request_estop();
  run_cycles(1);
  EXPECT_EQ(last_.state, SessionState::aborted);
  EXPECT_TRUE(supervisor_.is_latched(safety::Hazard::estop));
  EXPECT_TRUE(last_.buckle_powered) << "the therapist's e-stop keeps the foot strapped";
  run_for(0.5);
  for (int i = 0; i < 3; ++i)
    EXPECT_NE(canopen::decode_statusword(rig_.master().drive(i).statusword),
              canopen::PowerState::operation_enabled);
  EXPECT_EQ(send(CommandKind::resume), Rejection::latched);
  EXPECT_EQ(send(CommandKind::reset), Rejection::none);
  EXPECT_EQ(last_.state, SessionState::idle);
  EXPECT_EQ(send(CommandKind::home), Rejection::none);
  EXPECT_TRUE(run_until(SessionState::ready, 10.0));
}

TEST_F(EngineTest, ResetIsRefusedWhileTheHazardPersists) {
  make_ready();
  rig_.device().inject({sim::FaultKind::strap_open, 0, rig_.device().time_s()});
  run_for(0.1);
  EXPECT_EQ(last_.state, SessionState::aborted);
  EXPECT_EQ(send(CommandKind::reset), Rejection::hazard_present);
  EXPECT_EQ(last_.state, SessionState::aborted);
}

// A CiA 402 drive leaves its fault state only on a fault-reset edge, and the latch keeps the
// drives in quick stop: without the reset sending that edge, a drive fault could only be
// cleared by restarting the daemon. The reset clears it; the drive ends disabled, not enabled.
TEST_F(EngineTest, AResetClearsADriveFaultAndTheDriveStaysDisabled) {
  make_ready();
  rig_.device().inject({sim::FaultKind::drive_fault, 2, rig_.device().time_s()});
  ASSERT_TRUE(run_until(SessionState::aborted, 0.1));
  run_for(0.2);
  ASSERT_EQ(canopen::decode_statusword(rig_.master().drive(1).statusword),
            canopen::PowerState::fault);
  EXPECT_TRUE(supervisor_.is_latched(safety::Hazard::drive_fault));
  EXPECT_EQ(send_and_wait(CommandKind::reset, 1.0), Rejection::none);
  EXPECT_FALSE(supervisor_.latched());
  run_for(0.1);
  for (int i = 0; i < canopen::kDriveCount; ++i)
    EXPECT_EQ(canopen::decode_statusword(rig_.master().drive(i).statusword),
              canopen::PowerState::switch_on_disabled)
        << i;
  EXPECT_EQ(last_.state, SessionState::idle);  // nothing moves until it is homed again
  ASSERT_EQ(send(CommandKind::home), Rejection::none);
  EXPECT_TRUE(run_until(SessionState::ready, 10.0));
}

TEST_F(EngineTest, MasterLossLatchesAndTheResetStartsTheNodesAgain) {
  make_ready();
  const core::Plan plan(short_plan(2));
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  run_for(1.5);
  const double cut_s = rig_.device().time_s();
  rig_.device().inject({sim::FaultKind::master_loss, 0, cut_s});
  ASSERT_TRUE(run_until(SessionState::aborted, 0.1));
  run_for(0.3);  // the nodes' watch on the master times out and they report it
  EXPECT_TRUE(has_event(safety::Hazard::master_loss));
  EXPECT_TRUE(has_event(safety::Hazard::node_not_operational));
  EXPECT_TRUE(supervisor_.is_latched(safety::Hazard::master_loss));
  for (int slot = 0; slot < 4; ++slot) {
    EXPECT_EQ(rig_.device().nmt_state(slot), canopen::NmtState::pre_operational) << slot;
    EXPECT_EQ(rig_.master().nmt_state(slot), canopen::NmtState::pre_operational) << slot;
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(rig_.device().drive_state(i), canopen::PowerState::switch_on_disabled) << i;
  EXPECT_FALSE(rig_.device().buckle_powered());
  EXPECT_EQ(send(CommandKind::home), Rejection::latched);
  EXPECT_EQ(send(CommandKind::load, &plan), Rejection::latched);

  // While the nodes cannot hear the master, the reset cannot start them: refused at its
  // deadline, and nothing changed.
  EXPECT_EQ(send_and_wait(CommandKind::reset, 1.0), Rejection::hazard_present);
  EXPECT_TRUE(supervisor_.latched());
  while (rig_.device().time_s() < cut_s + sim::kMasterLossS + 0.05)
    run_cycles(1);
  // The cable is back: the nodes hear the heartbeat again (communication error cleared,
  // EMCY 0x0000, which is no hazard) but stay pre-operational and disabled until the reset.
  run_for(0.3);
  for (int slot = 0; slot < 4; ++slot) {
    EXPECT_EQ(rig_.device().nmt_state(slot), canopen::NmtState::pre_operational) << slot;
    EXPECT_EQ(rig_.device().error_register(slot), 0) << slot;
  }
  EXPECT_TRUE(rig_.device().watching_master());
  EXPECT_FALSE(has_event(safety::Hazard::emcy)) << "EMCY 0x8130 and 0x0000 are no other hazard";
  const std::size_t events_before = safety_.size();
  EXPECT_EQ(send_and_wait(CommandKind::reset, 1.0), Rejection::none);
  EXPECT_FALSE(supervisor_.latched());
  for (int slot = 0; slot < 4; ++slot)
    EXPECT_EQ(rig_.device().nmt_state(slot), canopen::NmtState::operational) << slot;
  EXPECT_EQ(last_.state, SessionState::idle);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(rig_.device().drive_state(i), canopen::PowerState::switch_on_disabled)
        << "a reset enables nothing";
  ASSERT_EQ(send(CommandKind::home), Rejection::none);
  ASSERT_TRUE(run_until(SessionState::ready, 10.0));
  EXPECT_TRUE(rig_.device().buckle_powered());
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  ASSERT_TRUE(run_until(SessionState::completed, plan.duration_s() + 1.0));
  for (std::size_t k = events_before; k < safety_.size(); ++k)
    ADD_FAILURE() << "after the reset: " << safety::to_string(safety_[k].kind);
}

// A node that rebooted lost its configuration (its PDOs, its watch on the master): the reset
// must not start it, only a new boot may.
TEST_F(EngineTest, AResetDoesNotStartANodeThatRebooted) {
  make_ready();
  rig_.device().inject({sim::FaultKind::node_reboot, 2, rig_.device().time_s()});
  ASSERT_TRUE(run_until(SessionState::aborted, 0.1));
  run_for(0.3);
  EXPECT_TRUE(rig_.master().needs_configuration(1));
  EXPECT_EQ(send(CommandKind::reset), Rejection::hazard_present);
  EXPECT_EQ(rig_.device().nmt_state(1), canopen::NmtState::pre_operational);
  EXPECT_TRUE(supervisor_.latched());
}

class LateCycleTest : public EngineTest {
 protected:
  /// One cycle `gap_s` after the last, then the device answers: the sample of that cycle.
  TelemetrySample cycle_after(double gap_s) {
    const double t = rig_.advance(gap_s);
    engine_.cycle(t);
    rig_.step_device();
    drain();
    return last_;
  }
  /// The largest change of the planned pose from one cycle to the next over `samples`.
  static double largest_step_rad(const std::vector<TelemetrySample>& samples, std::size_t from) {
    double worst = 0.0;
    for (std::size_t i = from + 1; i < samples.size(); ++i)
      for (std::size_t a = 0; a < 3; ++a)
        worst = std::max(
            worst, std::abs(samples[i].planned_pose_rad[a] - samples[i - 1].planned_pose_rad[a]));
    return worst;
  }
};

TEST_F(LateCycleTest, ALateCycleMovesThePlanOnOnePeriodAndNothingTrips) {
  make_ready();
  const core::Plan plan(short_plan(2));
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  run_for(1.6);  // past the ramp, at the plan's full 8 deg/s
  ASSERT_EQ(last_.state, SessionState::running);
  const std::size_t before = samples_.size() - 1;
  const double plan_t = last_.plan_t_s;
  // Three stalls of 30 ms, two cycles apart: the drives held their target through each, so the
  // plan does not move on at the stall and starts again from rest along its pause ramp
  // (restart_after_stall), less than a period a cycle.
  for (int k = 0; k < 3; ++k) {
    const double was = last_.plan_t_s;
    const TelemetrySample s = cycle_after(0.030);
    EXPECT_NEAR(s.plan_t_s - was, 0.0, 1e-9) << "stall " << k;
    run_cycles(2);
  }
  EXPECT_LT(last_.plan_t_s - plan_t, 6 * kCycle);
  // At 8 deg/s a period's step is 0.016 deg; the missed periods' motion (0.24 deg) would
  // have been one step.
  EXPECT_LT(largest_step_rad(samples_, before), 8.0 * kDeg * kCycle * 1.01);
  // Back at full speed, a cycle late by less than kStallRestartS moves the plan on one period.
  run_for(1.6);
  const double was = last_.plan_t_s;
  EXPECT_NEAR(cycle_after(kCycle + 0.008).plan_t_s - was, kCycle, 1e-9);
  run_for(1.0);
  EXPECT_TRUE(safety_.size() <= 1) << "only the start-up latch";
  EXPECT_FALSE(has_event(safety::Hazard::speed_exceeded));
  EXPECT_EQ(last_.state, SessionState::running);
}

TEST_F(LateCycleTest, ALateCycleDoesNotMakeAReturnToNeutralJump) {
  make_ready();
  const core::Plan plan(short_plan(2));
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  run_for(1.6);
  ASSERT_EQ(send(CommandKind::stop), Rejection::none);  // the way back to neutral: a transfer
  run_for(0.3);
  ASSERT_EQ(last_.state, SessionState::stopping);
  const std::size_t before = samples_.size() - 1;
  (void)cycle_after(0.030);
  (void)cycle_after(0.030);
  const double homing_rate = core::TransferLimits{}.rate_rad_s;
  EXPECT_LT(largest_step_rad(samples_, before), homing_rate * kCycle * 1.01);
  ASSERT_TRUE(run_until(SessionState::stopped, 10.0));
  EXPECT_FALSE(has_event(safety::Hazard::speed_exceeded));
}

}  // namespace
}  // namespace ankle::control
