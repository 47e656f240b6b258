// Active range's way back at the end of an attempt (core/active_motion.cpp): the patient still
// moving the foot fast towards the wall when the attempt's time is up. The return to neutral
// started from that speed within the transfer's 20 °/s² and ran the foot on past its wall and
// the patient's limit (seen on api.active_pushing: 16° at 16 °/s, 20.3° at the stop, a runaway
// and the patient's limit; which it was depended on the push's phase at the attempt's end, so
// a loaded machine's timing showed it now and then). Now the foot brakes within the admittance's
// acceleration bound first, the braking its walls are made for, and stops inside them.
#include <gtest/gtest.h>

#include <algorithm>

#include "active_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

TEST_F(ActiveResults, AnAttemptEndingWithTheFootMovingFastStopsInsideTheWall) {
  const core::ActiveSpec s = active_rom_one_way(3.0);
  const core::RomLimits limits = core::default_rom_limits();
  const core::ActiveProgram program(s, limits, 0.5 * kDeg, 1.0 / kCycle);
  const double t0 = until_interactive(program);
  ASSERT_GT(t0, 0.0);
  // The push starts late in the attempt: the foot is at speed when the time is up.
  push_ramp(12.0, t0 + s.rom.attempt_s - 0.7, 0.2);
  run_program(8.0);
  double furthest = 0.0, fastest_at_end = 0.0;
  for (const TelemetrySample& x : samples_) {
    furthest = std::max(furthest, x.measured_pose_rad[0]);
    if (x.active && x.active_phase == core::ActivePhase::returning && fastest_at_end == 0.0)
      fastest_at_end = x.measured_rate_rad_s[0];
  }
  EXPECT_GT(fastest_at_end, 10.0 * kDeg) << "the foot was moving fast as the attempt ended";
  const double wall = limits.positive_rad(0) - 0.5 * kDeg - 1.0 * kDeg;
  EXPECT_LE(furthest, wall + 0.3 * kDeg) << "beyond the wall by the way back";
  EXPECT_TRUE(std::all_of(safety_.begin(), safety_.end(), [](const safety::SafetyEvent& e) {
    return e.kind == safety::Hazard::restart;
  })) << "a safety stop on the way back";
  EXPECT_EQ(last_.state, SessionState::completed);
}

}  // namespace
}  // namespace ankle::control::test_engine
