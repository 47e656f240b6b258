// Every row of the hazard table of docs/safety.md, on the supervisor alone: detection in the cycle
// that reveals the hazard, the action, latching, reset only with the hazard gone, event contents.
#include "ankle/safety/supervisor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <vector>

#include "ankle/core/units.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::safety {
namespace {

constexpr double kCycle = 0.002;

// A supervisor past its start-up latch, and calm measurements to start from.
class SupervisorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sup_.latched());
    ASSERT_TRUE(sup_.is_latched(Hazard::restart));
    ASSERT_EQ(sup_.reset(calm()), ResetResult::ok);
    SafetyEvent e;
    while (sup_.pop_event(e)) {
    }
  }
  Measurements calm() {
    Measurements m;
    m.t_s = t_;
    m.force_n = {80, -60, 20};
    m.strap_closed = true;
    return m;
  }
  // Steps `cycles` cycles of `m` (time advancing) and returns the last verdict.
  Verdict run(Measurements m, int cycles = 1) {
    Verdict v;
    for (int k = 0; k < cycles; ++k) {
      t_ += kCycle;
      m.t_s = t_;
      v = sup_.check(m);
    }
    return v;
  }
  // Moves the forces of `m` to `target` at 1000 N/s (a real load changes smoothly: slower
  // than the 3000 N/s rate limit, and with a window std of ~14 N, under 30 N); returns the
  // first verdict that asks for an action, or the last one.
  Verdict ramp(Measurements m, std::array<double, 3> target) {
    std::array<double, 3> f = m.force_n;
    Verdict v;
    for (int k = 0; k < 10000; ++k) {
      bool done = true;
      for (std::size_t i = 0; i < 3; ++i) {
        const double step = std::clamp(target[i] - f[i], -2.0, 2.0);
        f[i] += step;
        done = done && f[i] == target[i];
      }
      m.force_n = f;
      v = run(m);
      if (v.action != Action::none || done) return v;
    }
    return v;
  }
  SafetyEvent only_event() {
    SafetyEvent e, extra;
    EXPECT_TRUE(sup_.pop_event(e));
    EXPECT_FALSE(sup_.pop_event(extra)) << "second event " << to_string(extra.kind);
    return e;
  }
  Supervisor sup_{SafetyLimits{}, kCycle};
  double t_ = 10.0;
};

TEST_F(SupervisorTest, CalmMeasurementsNeedNothing) {
  const Verdict v = run(calm(), 100);
  EXPECT_EQ(v.action, Action::none);
  EXPECT_FALSE(v.latched);
  SafetyEvent e;
  EXPECT_FALSE(sup_.pop_event(e));
}

TEST_F(SupervisorTest, ForceOverLimitStopsAndReleasesInTheSameCycle) {
  run(calm(), 30);
  Measurements m = calm();
  const Verdict v = ramp(m, {80, -320, 20});
  EXPECT_EQ(v.action, Action::quick_stop_release_buckle);
  EXPECT_TRUE(v.latched);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::force_over_limit);
  EXPECT_NEAR(e.value, 302, 1e-9);  // the first cycle over the limit
  EXPECT_DOUBLE_EQ(e.limit, 300);
  EXPECT_EQ(e.leg, 1);
  EXPECT_NEAR(e.t_s, t_, 1e-12);  // logged in the cycle that revealed it
  m.force_n = {80, -320, 20};
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);  // still over the limit
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);
}

TEST_F(SupervisorTest, AnAssessmentsTorqueBoundStopsAndReleasesOnlyWhileAssessing) {
  sup_.apply_patient_limits([] {
    SafetyLimits l;
    l.assessment_torque_nm = 15.0;
    return l;
  }());
  Measurements m = calm();
  m.in_motion = true;
  m.torque_nm = {0, -16.0, 0};  // on any axis
  EXPECT_EQ(run(m).action, Action::none) << "a plan is not an assessment";
  m.assessing = true;
  m.torque_nm = {14.9, 0, 0};
  EXPECT_EQ(run(m).action, Action::none);
  m.torque_nm = {0, -16.0, 0};
  const Verdict v = run(m);
  EXPECT_EQ(v.action, Action::quick_stop_release_buckle);
  EXPECT_TRUE(v.latched);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::torque_over_limit);
  EXPECT_DOUBLE_EQ(e.value, 16.0);
  EXPECT_DOUBLE_EQ(e.limit, 15.0);
  EXPECT_EQ(e.quantity, Quantity::torque_nm);
  EXPECT_EQ(unit_of(e.quantity), "N*m");
  m.torque_nm = {std::nan(""), 0, 0};
  EXPECT_TRUE(sup_.latched());
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);
  EXPECT_EQ(run(m).action, Action::quick_stop_release_buckle) << "NaN fails closed";
}

TEST_F(SupervisorTest, AnAssessmentMovesAtMostAtItsOwnSpeedLimit) {
  Measurements m = calm();
  m.in_motion = true;
  m.measured_rate_rad_s = {core::deg_to_rad(6.5), 0, 0};  // fine for a plan
  EXPECT_EQ(run(m).action, Action::none);
  m.assessing = true;
  const Verdict v = run(m);
  EXPECT_EQ(v.action, Action::quick_stop);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::speed_exceeded);
  EXPECT_NEAR(e.limit, core::deg_to_rad(6.0), 1e-12);
}

TEST_F(SupervisorTest, ForceFluctuationByWindowStdAndByRate) {
  run(calm(), 30);
  Measurements m = calm();
  for (int k = 0; k < 25; ++k) {  // ±40 N around 100 N, alternating slowly enough for the rate
    m.force_n[0] = 100 + ((k / 5) % 2 ? 40.0 : -40.0) * 0.999;
    const Verdict v = run(m);
    if (v.action != Action::none) break;
  }
  EXPECT_TRUE(sup_.is_latched(Hazard::force_fluctuation));
  SafetyEvent e;
  ASSERT_TRUE(sup_.pop_event(e));
  EXPECT_EQ(e.kind, Hazard::force_fluctuation);
  EXPECT_EQ(e.action, Action::quick_stop_release_buckle);
  // A slip: 10 N in one 2 ms cycle is 5000 N/s > 3000 N/s.
  Supervisor fresh(SafetyLimits{}, kCycle);
  (void)fresh.reset(calm());
  Measurements a = calm();
  a.t_s = 1.0;
  (void)fresh.check(a);
  a.t_s += kCycle;
  a.force_n[2] += 10;
  EXPECT_EQ(fresh.check(a).action, Action::quick_stop_release_buckle);
}

TEST_F(SupervisorTest, LoadReversalReversesToNeutralWithoutLatching) {
  Measurements m = calm();
  m.in_motion = true;
  m.commanded_leg_velocity_m_s = {0.01, -0.01, 0};
  EXPECT_EQ(ramp(m, {150, -150, 0}).action, Action::none);  // under the reversal limit
  m.force_n = {150, -150, 0};
  const Verdict v = ramp(m, {150, -230, 0});  // leg 2 retracts against rising resistance
  EXPECT_EQ(v.action, Action::reverse_to_neutral);
  EXPECT_FALSE(v.latched);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::load_reversal);
  EXPECT_EQ(e.leg, 1);
  EXPECT_NEAR(e.value, 202, 1e-9);
  // The same force with the motion is no reversal.
  m.force_n = {150, -204, 0};
  m.commanded_leg_velocity_m_s = {0.01, 0.01, 0};
  EXPECT_EQ(run(m).action, Action::none);
}

TEST_F(SupervisorTest, RomStrokeSpeedAccelerationAndTracking) {
  Measurements m = calm();
  m.in_motion = true;
  m.commanded_pose = {core::deg_to_rad(29), 0, 0};  // commanded beyond plantarflexion
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::rom_exceeded));
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);

  m = calm();
  m.measured_pose = {0, 0, core::deg_to_rad(-45)};  // measured far beyond abduction, at rest
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);

  m = calm();
  m.actual_displacement_m = {0, 0.101, 0};
  m.commanded_displacement_m = m.actual_displacement_m;
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::stroke_exceeded));
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);

  m = calm();
  m.in_motion = true;
  m.measured_rate_rad_s = {0, core::deg_to_rad(31), 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::speed_exceeded));
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);

  m = calm();
  m.in_motion = true;
  m.commanded_accel_rad_s2 = {core::deg_to_rad(61), 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::acceleration_exceeded));
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);

  m = calm();
  m.in_motion = true;
  m.commanded_displacement_m = {0.020, 0, 0};
  m.actual_displacement_m = {0.0165, 0, 0};  // 3.5 mm behind
  EXPECT_EQ(run(m).action, Action::quick_stop);
  SafetyEvent e;
  bool tracking = false;
  while (sup_.pop_event(e))
    tracking = tracking || (e.kind == Hazard::tracking_error && e.leg == 0);
  EXPECT_TRUE(tracking);
  EXPECT_TRUE(sup_.is_latched(Hazard::tracking_error));
}

TEST_F(SupervisorTest, CanopenHazardsStopReleaseAndLatch) {
  struct Case {
    Hazard hazard;
    void (*set)(Measurements&);
    bool persists;  // the condition itself stays until it is cleared
  };
  const Case cases[] = {
      {Hazard::drive_fault, [](Measurements& m) { m.drive_fault[2] = true; }, true},
      {Hazard::emcy, [](Measurements& m) { m.emcy = true, m.emcy_node = 2; }, false},
      {Hazard::heartbeat_loss, [](Measurements& m) { m.heartbeat_lost[0] = true; }, true},
      {Hazard::node_reboot, [](Measurements& m) { m.node_rebooted = true, m.rebooted_node = 1; },
       false},
      {Hazard::bus_off, [](Measurements& m) { m.bus_off = true; }, true},
      {Hazard::can_error, [](Measurements& m) { m.can_error = true, m.can_errno = ENETDOWN; },
       true},
      {Hazard::stop_button, [](Measurements& m) { m.stop_pressed = true; }, true},
      {Hazard::master_loss, [](Measurements& m) { m.master_lost = true, m.master_lost_node = 3; },
       false},
      {Hazard::node_not_operational, [](Measurements& m) { m.node_operational[3] = false; }, true},
      // A bus description's separate measuring node (slot 4) is watched like the others.
      {Hazard::heartbeat_loss, [](Measurements& m) { m.heartbeat_lost[4] = true; }, true},
      {Hazard::node_not_operational, [](Measurements& m) { m.node_operational[4] = false; }, true},
  };
  for (const Case& c : cases) {
    Measurements m = calm();
    c.set(m);
    const Verdict v = run(m);
    EXPECT_EQ(v.action, Action::quick_stop_release_buckle) << to_string(c.hazard);
    EXPECT_TRUE(sup_.is_latched(c.hazard)) << to_string(c.hazard);
    const SafetyEvent e = only_event();
    EXPECT_EQ(e.kind, c.hazard);
    if (c.persists) {
      EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present) << to_string(c.hazard);
    }
    run(calm());  // the latch holds after the condition is gone...
    EXPECT_TRUE(sup_.latched()) << to_string(c.hazard);
    EXPECT_EQ(sup_.reset(calm()), ResetResult::ok) << to_string(c.hazard);  // ...until reset
  }
}

// A failed forward kinematics leaves measured_pose at the last good value: the ROM and speed
// checks would watch the past while the legs go on moving.
TEST_F(SupervisorTest, AnUnknownPoseStopsAndHoldsUntilAPoseFitsAgain) {
  Measurements m = calm();
  m.pose_known = false;
  EXPECT_EQ(run(m).action, Action::quick_stop);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::pose_unknown);
  EXPECT_EQ(e.action, Action::quick_stop);  // the strap stays on the stopped platform
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);
  run(calm());
  EXPECT_TRUE(sup_.is_latched(Hazard::pose_unknown));
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);
}

TEST_F(SupervisorTest, CanErrorNamesTheErrorNumber) {
  Measurements m = calm();
  m.can_error = true;
  m.can_errno = ENETDOWN;
  EXPECT_EQ(run(m).action, Action::quick_stop_release_buckle);
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::can_error);
  EXPECT_EQ(e.value, ENETDOWN);
  EXPECT_EQ(run(m, 10).action, Action::quick_stop_release_buckle);
  SafetyEvent again;
  EXPECT_FALSE(sup_.pop_event(again));  // one event while the link stays down
}

// A node that lost the master has protected itself and sits pre-operational: the latch
// cannot be reset until every node is operational again (the engine's reset starts them).
TEST_F(SupervisorTest, MasterLossNamesTheNodeAndHoldsUntilEveryNodeIsOperational) {
  Measurements m = calm();
  m.master_lost = true;
  m.master_lost_node = 10;
  m.node_operational = {true, false, true, false, true};
  m.node_ids = {1, 2, 3, 10, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop_release_buckle);
  SafetyEvent e;
  std::vector<SafetyEvent> events;
  while (sup_.pop_event(e))
    events.push_back(e);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, Hazard::master_loss);
  EXPECT_EQ(events[0].value, 10.0);
  EXPECT_EQ(events[0].quantity, Quantity::node);
  EXPECT_EQ(events[1].kind, Hazard::node_not_operational);
  EXPECT_EQ(events[1].value, 2.0) << "the first node not operational";
  EXPECT_EQ(events[1].leg, 1);
  m.master_lost = false;  // the EMCY was a one-off; the nodes' state is not
  run(m);
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);
  m.node_operational = {true, true, true, true, true};
  run(m);
  EXPECT_EQ(sup_.reset(m), ResetResult::ok);
  EXPECT_EQ(to_string(Hazard::master_loss), "master_loss");
  EXPECT_EQ(to_string(Hazard::node_not_operational), "node_not_operational");
}

TEST_F(SupervisorTest, StrapOpenedStopsWithoutReleasingTheBuckle) {
  Measurements m = calm();
  m.strap_closed = false;
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_EQ(only_event().kind, Hazard::strap_opened);
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);
  EXPECT_EQ(sup_.reset(calm()), ResetResult::ok);
}

// Issue 13 finding 5: a foot resting just beyond a ROM limit after a peak kept the fault for
// ever. A reset is allowed; the way back is supervised: inwards only, at low speed.
TEST_F(SupervisorTest, LatchedRomJustBeyondTheLimitResetsIntoASupervisedWayBack) {
  Measurements m = calm();
  const double limit = sup_.limits().rom.plantarflexion_rad;
  m.measured_pose = {limit + core::deg_to_rad(0.005), 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  ASSERT_TRUE(sup_.is_latched(Hazard::rom_exceeded));
  ASSERT_EQ(sup_.reset(m), ResetResult::ok);
  EXPECT_TRUE(sup_.recovering());
  // Back towards neutral at 9 deg/s: no hazard, and the bound follows the foot inwards.
  m.in_motion = true;
  m.measured_rate_rad_s = {core::deg_to_rad(-9), 0, 0};
  m.commanded_rate_rad_s = m.measured_rate_rad_s;
  for (int i = 0; i < 10; ++i) {
    m.measured_pose[0] -= core::deg_to_rad(0.018);
    m.commanded_pose = m.measured_pose;
    EXPECT_EQ(run(m).action, Action::none) << i;
  }
  EXPECT_FALSE(sup_.recovering()) << "back within the limit: an ordinary check again";
  EXPECT_FALSE(sup_.latched());

  // Outwards again during a recovery: the ratcheted bound trips it.
  m = calm();
  m.measured_pose = {limit + core::deg_to_rad(2.0), 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  ASSERT_EQ(sup_.reset(m), ResetResult::ok);
  m.measured_pose[0] -= core::deg_to_rad(1.0);  // inwards by 1 deg
  EXPECT_EQ(run(m).action, Action::none);
  m.measured_pose[0] += core::deg_to_rad(0.5);  // out again, beyond the tolerance
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::rom_exceeded));

  // Too fast on the way back.
  ASSERT_EQ(sup_.reset(m), ResetResult::ok);
  m.in_motion = true;
  m.measured_rate_rad_s = {core::deg_to_rad(-20), 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(sup_.is_latched(Hazard::speed_exceeded));

  // Far beyond, or a stroke limit: no reset.
  m = calm();
  m.measured_pose = {limit + core::deg_to_rad(6.0), 0, 0};
  (void)run(m);
  EXPECT_EQ(sup_.reset(m), ResetResult::hazard_present);
}

TEST_F(SupervisorTest, DeadmanPausesAfterTwoSecondsWithoutKeepalive) {
  Measurements m = calm();
  m.in_motion = true;
  m.deadman_armed = true;
  m.last_keepalive_s = t_;
  EXPECT_EQ(run(m, 950).action, Action::none);  // 1.9 s
  EXPECT_EQ(run(m, 60).action, Action::pause);  // past 2 s
  EXPECT_FALSE(sup_.latched());
  const SafetyEvent e = only_event();
  EXPECT_EQ(e.kind, Hazard::deadman);
  EXPECT_GT(e.value, 2.0);
  m.deadman_armed = false;  // not armed: no dead-man
  EXPECT_EQ(run(m).action, Action::none);
}

TEST_F(SupervisorTest, OneEventPerOnsetAndNanFailsClosed) {
  Measurements m = calm();
  for (double f = 80; f <= 400; f += 2) {  // through the limit and beyond, smoothly
    m.force_n[0] = f;
    run(m);
  }
  run(m, 50);  // and held there
  EXPECT_EQ(only_event().kind, Hazard::force_over_limit);
  m.force_n[0] = std::nan("");
  Supervisor fresh(SafetyLimits{}, kCycle);
  (void)fresh.reset(calm());
  EXPECT_EQ(fresh.check(m).action, Action::quick_stop_release_buckle);
}

TEST(Supervisor, StartsLatchedUntilAPersonResets) {
  Supervisor sup(SafetyLimits{}, kCycle);
  Measurements calm;
  const Verdict v = sup.check(calm);
  EXPECT_TRUE(v.latched);
  SafetyEvent e;
  ASSERT_TRUE(sup.pop_event(e));
  EXPECT_EQ(e.kind, Hazard::restart);
  EXPECT_EQ(sup.reset(calm), ResetResult::ok);
  EXPECT_EQ(sup.reset(calm), ResetResult::nothing_to_reset);
}

// Issue 16: before the I/O node's first TPDO the strap and stop inputs are unknown. Reading
// them as "open" raised a false strap alarm at every start; unknown raises nothing, and the
// start-up latch holds (reset refused) until the inputs are known, so nothing moves blind.
TEST(Supervisor, UnknownInputsRaiseNoAlarmAndHoldTheStartUpLatch) {
  Supervisor sup(SafetyLimits{}, kCycle);
  Measurements unknown;
  unknown.io_known = false;
  unknown.strap_closed = false;  // what the master holds before any TPDO
  for (int k = 0; k < 50; ++k) {
    unknown.t_s = k * kCycle;
    const Verdict v = sup.check(unknown);
    EXPECT_TRUE(v.latched);
  }
  EXPECT_EQ(sup.latched_mask(), 1U << static_cast<unsigned>(Hazard::restart))
      << "only the start-up latch, no strap or stop-button fault";
  SafetyEvent e;
  ASSERT_TRUE(sup.pop_event(e));
  EXPECT_EQ(e.kind, Hazard::restart);
  EXPECT_FALSE(sup.pop_event(e)) << "no other event: " << to_string(e.kind);
  EXPECT_EQ(sup.reset(unknown), ResetResult::hazard_present) << "inputs nobody has read";
  Measurements known = unknown;
  known.io_known = true;
  known.strap_closed = true;
  EXPECT_EQ(sup.check(known).action, Action::none);
  EXPECT_EQ(sup.reset(known), ResetResult::ok);
  // Known and open is the real hazard again.
  known.strap_closed = false;
  EXPECT_EQ(sup.check(known).action, Action::quick_stop);
  EXPECT_TRUE(sup.is_latched(Hazard::strap_opened));
}

TEST(Supervisor, PatientLimitsOnlyNarrow) {
  SafetyLimits patient;
  patient.force_n = 150;
  patient.reversal_n = 500;  // wider than the device: ignored
  patient.rom.plantarflexion_rad = core::deg_to_rad(10);
  const SafetyLimits r = SafetyLimits{}.narrowed_by(patient);
  EXPECT_EQ(r.force_n, 150);
  EXPECT_EQ(r.reversal_n, 200);
  EXPECT_NEAR(r.rom.plantarflexion_rad, core::deg_to_rad(10), 1e-15);
  EXPECT_NEAR(r.rom.dorsiflexion_rad, core::deg_to_rad(28), 1e-15);
}

TEST(Supervisor, CheckDoesNotAllocate) {
  Supervisor sup(SafetyLimits{}, kCycle);
  Measurements m;
  m.in_motion = true;
  m.commanded_leg_velocity_m_s = {0.01, 0, 0};
  const test::AllocationScope scope;
  for (int k = 0; k < 1000; ++k) {
    m.t_s = k * kCycle;
    m.force_n = {100.0 + k % 7, -50, 400.0 * (k % 100 == 0)};
    (void)sup.check(m);
    SafetyEvent e;
    while (sup.pop_event(e)) {
    }
  }
  EXPECT_EQ(scope.allocations(), 0u);
}

}  // namespace
}  // namespace ankle::safety
