// No motion without force data, end to end on the simulated device (docs/safety.md,
// `force_missing`, `pdo_length`): a drive that sends short TPDO2s, one that sends none, and one
// that stops sending in the middle of a session. Each is refused before anything moves or
// latched within kForceMissingCycles; never a session without force supervision.
#include <algorithm>

#include "engine_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

sim::SimConfig with_quirk(sim::NodeQuirks q) {
  sim::SimConfig c;
  c.quirks.push_back(std::move(q));
  return c;
}

class ShortTpdo2 : public EngineTest {
 protected:
  ShortTpdo2() : EngineTest({}, with_quirk({.node = 2, .tpdo2_bytes = 4})) {}
};
class NoTpdo2 : public EngineTest {
 protected:
  NoTpdo2() : EngineTest({}, with_quirk({.node = 3, .no_tpdo2 = true})) {}
};

const safety::SafetyEvent* find(const std::vector<safety::SafetyEvent>& events, safety::Hazard h) {
  const auto it = std::find_if(events.begin(), events.end(),
                               [h](const safety::SafetyEvent& e) { return e.kind == h; });
  return it == events.end() ? nullptr : &*it;
}

TEST_F(ShortTpdo2, IsANamedFaultAndNothingIsEverEnabled) {
  run_for(0.1);
  const safety::SafetyEvent* length = find(safety_, safety::Hazard::pdo_length);
  ASSERT_NE(length, nullptr);
  EXPECT_EQ(length->cob_id, 0x282);
  EXPECT_EQ(length->leg, 1);
  EXPECT_EQ(length->value, 4.0);
  EXPECT_EQ(length->limit, 8.0);  // force, velocity, torque actual
  const safety::SafetyEvent* missing = find(safety_, safety::Hazard::force_missing);
  ASSERT_NE(missing, nullptr);
  EXPECT_EQ(missing->leg, 1);
  EXPECT_EQ(send(CommandKind::reset), Rejection::hazard_present);
  EXPECT_NE(send(CommandKind::home), Rejection::none);
  run_for(0.5);
  for (int leg = 0; leg < 3; ++leg)
    EXPECT_NE(rig_.device().drive_state(leg), canopen::PowerState::operation_enabled) << leg;
}

TEST_F(NoTpdo2, IsRefusedBeforeAnyMotionNamingTheLeg) {
  run_for(0.1);
  const safety::SafetyEvent* missing = find(safety_, safety::Hazard::force_missing);
  ASSERT_NE(missing, nullptr);
  EXPECT_EQ(missing->leg, 2);
  EXPECT_EQ(send(CommandKind::reset), Rejection::hazard_present);
  run_for(0.5);
  for (int leg = 0; leg < 3; ++leg)
    EXPECT_NE(rig_.device().drive_state(leg), canopen::PowerState::operation_enabled) << leg;
}

class Tpdo2StopsMidSession : public EngineTest {
 protected:
  // Drive 1's load cell goes quiet at 20 s of device time (the rig's clock is the device's).
  static constexpr double kStopS = 20.0;
  Tpdo2StopsMidSession() : EngineTest({}, with_quirk({.node = 1, .tpdo2_stops_at_s = kStopS})) {}
};

TEST_F(Tpdo2StopsMidSession, LatchesWithinThreeCyclesOfTheLastReading) {
  make_ready();
  ASSERT_LT(rig_.now_s(), kStopS - 2.0)
      << "the boot and the move to neutral took longer than planned";
  while (rig_.now_s() < kStopS - 1.0)
    run_cycles(1);
  const core::Plan plan(short_plan(3));
  ASSERT_EQ(send(CommandKind::load, &plan), Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  ASSERT_TRUE(run_until(SessionState::aborted, 5.0)) << "the session ran on without force";
  const safety::SafetyEvent* missing = find(safety_, safety::Hazard::force_missing);
  ASSERT_NE(missing, nullptr);
  EXPECT_EQ(missing->leg, 0);
  EXPECT_GT(missing->t_s, kStopS);
  // The last reading came in the cycle before kStopS; the fault latches 3 cycles later.
  EXPECT_LE(missing->t_s, kStopS + (safety::kForceMissingCycles + 1) * kCycle + 1e-9);
  EXPECT_EQ(missing->action, safety::Action::quick_stop);
  EXPECT_TRUE(supervisor_.is_latched(safety::Hazard::force_missing));
}

}  // namespace
}  // namespace ankle::control::test_engine
