// Reset & home after an active program stopped the foot at the patient's limit
// (docs/safety.md "Recovery"), with the patient pushing on outwards all the while, as the
// simulated patient's script does on the tablet: the reset is allowed (only ROM violated, by
// less than 5°), and home brings the foot back to neutral slowly (the recovery's 12 °/s), the
// ROM bound following it inwards, with no new stop. The program's walls here lie beyond the
// supervisor's limit on purpose: that is how the foot got there (the way back's overshoot fixed
// in core/active_motion.cpp; active_rom_return_test.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "active_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

TEST_F(ActiveResults, ResetAndHomeBringTheFootBackFromThePatientsLimitWhileTheyPush) {
  const core::ActiveSpec s = active_rom_one_way(6.0);
  const core::ActiveProgram program(s, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  make_ready();
  safety::SafetyLimits patient;
  patient.rom.plantarflexion_rad = 12.0 * kDeg;
  Command c;
  c.kind = CommandKind::load;
  c.id = ++next_id_;
  c.active = &program;
  c.session_id = 9;
  c.patient_limits = patient;
  ASSERT_TRUE(engine_.submit(c));
  run_cycles(1);
  ASSERT_EQ(acks_.back().rejection, Rejection::none);
  ASSERT_EQ(send(CommandKind::start), Rejection::none);
  push_ramp(8.0, rig_.now_s() + 1.0, 1.0);  // within the spasm's rise rate
  run_program(8.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  ASSERT_FALSE(safety_.empty());
  EXPECT_TRUE(std::any_of(
      safety_.begin(), safety_.end(),
      [](const safety::SafetyEvent& x) { return x.kind == safety::Hazard::rom_exceeded; }))
      << safety::to_string(safety_.back().kind) << " at " << safety_.back().t_s;
  run_program(0.5);  // stopped
  const double stopped_at = last_.measured_pose_rad[0];
  // At the limit: the quick stop caught it as it crossed (11.7° seen, the legs' give under the
  // push taken back once the drives hold).
  EXPECT_GT(stopped_at, 11.0 * kDeg) << "the foot stopped at the patient's limit";
  safety_.clear();
  // As the tablet does: reset, then home, the patient pushing on.
  ASSERT_EQ(send_and_wait(CommandKind::reset, 1.0), Rejection::none);
  ASSERT_EQ(send(CommandKind::home), Rejection::none);
  double fastest = 0.0;
  for (int k = 0; k < 10000 && last_.state != SessionState::ready; ++k) {
    one_cycle(true);
    fastest = std::max(fastest, std::abs(last_.measured_rate_rad_s[0]));
    ASSERT_FALSE(is_terminal(last_.state)) << to_string(last_.state);
  }
  EXPECT_EQ(last_.state, SessionState::ready);
  EXPECT_LT(std::abs(last_.measured_pose_rad[0]), 0.5 * kDeg);
  EXPECT_LE(fastest, 12.5 * kDeg) << "slow on the way back";
  for (const safety::SafetyEvent& x : safety_)
    ADD_FAILURE() << "on the way back: " << safety::to_string(x.kind) << " " << x.value;
}

}  // namespace
}  // namespace ankle::control::test_engine
