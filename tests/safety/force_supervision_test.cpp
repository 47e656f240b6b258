// No motion without force data (docs/safety.md, `force_missing` and `pdo_length`), on the
// supervisor alone: the start-up latch waits for every load cell, a load cell that goes quiet
// latches within kForceMissingCycles, and a PDO of the wrong length is a named, latched fault.
#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "ankle/safety/supervisor.hpp"

namespace ankle::safety {
namespace {

constexpr double kCycle = 0.002;

Measurements calm(double t_s) {
  Measurements m;
  m.t_s = t_s;
  m.force_n = {80, -60, 20};
  return m;
}

std::vector<SafetyEvent> drain(Supervisor& s) {
  std::vector<SafetyEvent> out;
  SafetyEvent e;
  while (s.pop_event(e))
    out.push_back(e);
  return out;
}

TEST(ForceSupervision, TheStartUpLatchIsNotResetUntilEveryLoadCellHasReported) {
  for (std::size_t leg = 0; leg < 3; ++leg) {
    SCOPED_TRACE(leg);
    Supervisor s({}, kCycle);
    Measurements m = calm(0.002);
    m.force_valid[leg] = false;  // no TPDO2 from this drive yet
    (void)s.check(m);
    EXPECT_EQ(s.reset(m), ResetResult::hazard_present);
    EXPECT_TRUE(s.is_latched(Hazard::restart));
    m.force_valid[leg] = true;
    (void)s.check(m);
    EXPECT_EQ(s.reset(m), ResetResult::ok);
  }
}

TEST(ForceSupervision, ALoadCellThatGoesQuietLatchesOnTheThirdMissedCycle) {
  for (std::size_t leg = 0; leg < 3; ++leg) {
    SCOPED_TRACE(leg);
    Supervisor s({}, kCycle);
    double t = 0.002;
    ASSERT_EQ(s.reset(calm(t)), ResetResult::ok);
    (void)drain(s);
    Measurements m = calm(t);
    for (std::uint32_t missed = 1; missed < kForceMissingCycles; ++missed) {
      m.t_s = t += kCycle;
      m.force_missed_cycles[leg] = missed;  // a late answer or two: still supervised
      const Verdict v = s.check(m);
      EXPECT_EQ(v.action, Action::none) << missed;
      EXPECT_FALSE(v.latched);
    }
    m.t_s = t += kCycle;
    m.force_missed_cycles[leg] = kForceMissingCycles;
    const Verdict v = s.check(m);
    EXPECT_EQ(v.action, Action::quick_stop);
    EXPECT_TRUE(v.latched);
    EXPECT_TRUE(s.is_latched(Hazard::force_missing));
    const auto events = drain(s);
    ASSERT_EQ(events.size(), 1u);
    EXPECT_EQ(events[0].kind, Hazard::force_missing);
    EXPECT_EQ(events[0].leg, static_cast<std::int8_t>(leg));
    EXPECT_DOUBLE_EQ(events[0].value, kForceMissingCycles * kCycle);
    EXPECT_DOUBLE_EQ(events[0].limit, kForceMissingCycles * kCycle);
    EXPECT_EQ(events[0].quantity, Quantity::time_s);
    // Still quiet: the reset is refused; reporting again, it is allowed.
    EXPECT_EQ(s.reset(m), ResetResult::hazard_present);
    m.force_missed_cycles[leg] = 0;
    EXPECT_EQ(s.reset(m), ResetResult::ok);
  }
}

TEST(ForceSupervision, TheMissingTimeCanOnlyLengthenTheThreeCycles) {
  // 20 ms at 2 ms cycles: ten missed cycles latch, nine do not. At 10 ms cycles (100 Hz) the
  // default is still three cycles (30 ms), and a setting shorter than three cycles is three.
  SafetyLimits limits;
  limits.force_missing_s = 0.020;
  Supervisor s(limits, kCycle);
  double t = 0.002;
  ASSERT_EQ(s.reset(calm(t)), ResetResult::ok);
  (void)drain(s);
  Measurements m = calm(t);
  m.t_s = t += kCycle;
  m.force_missed_cycles[1] = 9;
  EXPECT_EQ(s.check(m).action, Action::none);
  m.t_s = t += kCycle;
  m.force_missed_cycles[1] = 10;
  EXPECT_EQ(s.check(m).action, Action::quick_stop);
  EXPECT_TRUE(s.is_latched(Hazard::force_missing));

  SafetyLimits short_limits;
  short_limits.force_missing_s = 0.004;
  for (const auto& [case_limits, cycle_s] :
       {std::pair{SafetyLimits{}, 0.010}, std::pair{short_limits, kCycle}}) {
    Supervisor slow(case_limits, cycle_s);
    double ts = cycle_s;
    ASSERT_EQ(slow.reset(calm(ts)), ResetResult::ok);
    Measurements q = calm(ts);
    for (std::uint32_t missed = 1; missed < kForceMissingCycles; ++missed) {
      q.t_s = ts += cycle_s;
      q.force_missed_cycles[0] = missed;
      EXPECT_EQ(slow.check(q).action, Action::none) << missed;
    }
    q.t_s = ts += cycle_s;
    q.force_missed_cycles[0] = kForceMissingCycles;
    EXPECT_EQ(slow.check(q).action, Action::quick_stop);
  }
  // A patient's limits leave the device's setting as it is.
  SafetyLimits patient;
  EXPECT_DOUBLE_EQ(limits.narrowed_by(patient).force_missing_s, 0.020);
}

TEST(ForceSupervision, AQuietLegsStaleForceIsNotCheckedAsIfItWereCurrent) {
  // The last reading of a quiet load cell was over the limit: a stale value must not trip
  // force_over_limit as if it were now, and must not hide force_missing either.
  Supervisor s({}, kCycle);
  ASSERT_EQ(s.reset(calm(0.002)), ResetResult::ok);
  (void)drain(s);
  Measurements m = calm(0.004);
  m.force_n[1] = 900.0;
  m.force_missed_cycles[1] = kForceMissingCycles + 5;
  (void)s.check(m);
  EXPECT_TRUE(s.is_latched(Hazard::force_missing));
  EXPECT_FALSE(s.is_latched(Hazard::force_over_limit));
}

TEST(ForceSupervision, ARateIsOverTheDrivesTimeBetweenTheReadingsNotTheLoopsCycle) {
  // Each cycle reads what the drives sampled at the previous cycle's SYNC. After an 80 ms stall
  // the late cycle still reads the sample from before it; the next cycle, 2 ms later, reads what
  // the drives did through the stall: 6.2 N in 80 ms is 78 N/s, not 3100 N/s (the session the
  // outside probe's login flood stalled was aborted so). The same change between two readings a
  // period apart is still a fluctuation, before the stall and after it.
  const double jump_n = 6.2;  // over 2 ms: 3100 N/s, beyond the default 3000 N/s
  for (const bool real_jump : {false, true}) {
    SCOPED_TRACE(real_jump);
    Supervisor s({}, kCycle);
    double t = 0.002;
    ASSERT_EQ(s.reset(calm(t)), ResetResult::ok);
    (void)drain(s);
    Measurements m = calm(t);
    for (int k = 0; k < 10; ++k) {
      m.t_s = t += kCycle;
      ASSERT_EQ(s.check(m).action, Action::none);
    }
    m.t_s = t += 0.080;  // the stall's late cycle: the reading sampled before it
    if (real_jump) m.force_n[1] += jump_n;
    const Verdict late = s.check(m);
    m.t_s = t += kCycle;  // the hold through the stall, read now
    if (!real_jump) m.force_n[1] += jump_n;
    const Verdict after = s.check(m);
    const auto events = drain(s);
    if (!real_jump) {
      EXPECT_EQ(late.action, Action::none);
      EXPECT_EQ(after.action, Action::none);
      EXPECT_TRUE(events.empty());
    } else {
      EXPECT_EQ(late.action, Action::quick_stop_release_buckle);
      ASSERT_EQ(events.size(), 1u);
      EXPECT_EQ(events[0].kind, Hazard::force_fluctuation);
      EXPECT_EQ(events[0].leg, 1);
      EXPECT_NEAR(events[0].value, jump_n / kCycle, 1e-6);
    }
  }
  // Two ordinary cycles: the same change a period apart.
  Supervisor s({}, kCycle);
  ASSERT_EQ(s.reset(calm(0.002)), ResetResult::ok);
  (void)drain(s);
  Measurements m = calm(0.004);
  EXPECT_EQ(s.check(m).action, Action::none);
  m.t_s = 0.006;
  EXPECT_EQ(s.check(m).action, Action::none);
  m.t_s = 0.008;
  m.force_n[2] -= jump_n;
  EXPECT_EQ(s.check(m).action, Action::quick_stop_release_buckle);
}

TEST(ForceSupervision, APdoOfTheWrongLengthIsANamedLatchedFault) {
  Supervisor s({}, kCycle);
  ASSERT_EQ(s.reset(calm(0.002)), ResetResult::ok);
  (void)drain(s);
  Measurements m = calm(0.004);
  m.pdo_length_fault = true;
  m.pdo_length_cob_id = 0x282;
  m.pdo_expected_bytes = 6;
  m.pdo_received_bytes = 4;
  m.pdo_length_leg = 1;
  const Verdict v = s.check(m);
  EXPECT_EQ(v.action, Action::quick_stop);
  EXPECT_TRUE(s.is_latched(Hazard::pdo_length));
  const auto events = drain(s);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, Hazard::pdo_length);
  EXPECT_EQ(events[0].cob_id, 0x282);
  EXPECT_EQ(events[0].value, 4.0);
  EXPECT_EQ(events[0].limit, 6.0);
  EXPECT_EQ(events[0].leg, 1);
  EXPECT_EQ(events[0].quantity, Quantity::bytes);
  EXPECT_EQ(unit_of(events[0].quantity), "B");
  // One event per onset, not one per cycle.
  m.t_s += kCycle;
  (void)s.check(m);
  EXPECT_TRUE(drain(s).empty());
  EXPECT_EQ(s.reset(m), ResetResult::hazard_present);
  m.pdo_length_fault = false;
  EXPECT_EQ(s.reset(m), ResetResult::ok);
}

TEST(ForceSupervision, EveryHazardHasANameAndTheNewOnesAreSpelledAsTheApiDoes) {
  EXPECT_EQ(to_string(Hazard::force_missing), "force_missing");
  EXPECT_EQ(to_string(Hazard::pdo_length), "pdo_length");
  for (std::size_t h = 0; h < kHazardCount; ++h)
    EXPECT_FALSE(to_string(static_cast<Hazard>(h)).empty()) << h;
  EXPECT_LE(kHazardCount, 64u) << "the latch mask is 64 bits";
}

}  // namespace
}  // namespace ankle::safety
