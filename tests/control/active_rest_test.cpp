// The torque's zero at rest on the simulated device, through CAN (docs/training-modes.md, "The
// zero at rest"; issue 27): a patient who pushes through every window of the zero is refused
// (the session stops without an exercise, says why, and the foot is back at neutral), and a
// patient who pushes during the first window and then relaxes is zeroed in a later window, after
// which the peaks are theirs within 5 %. Before, the zero was taken whatever the patient did: a
// push during it shifted every torque after it (peaks of 21 N·m for a 12 N·m patient).
#include <array>
#include <string>

#include "active_fixture.hpp"
#include "ankle/core/active_program.hpp"

namespace ankle::control::test_engine {
namespace {

/// issue 27's patient: 12 N·m at 0.25 Hz on plantar-/dorsiflexion, from `start_s` (device s).
void push_sinusoid_from(sim::SimDevice& device, double start_s) {
  std::array<sim::EffortScript, 3> e{};
  e[0].kind = sim::EffortKind::sinusoid;
  e[0].torque_nm = 12.0;
  e[0].frequency_hz = 0.25;
  e[0].start_s = start_s;
  device.set_patient_effort(e);
}

core::ActiveSpec program_spec(bool isokinetic) {
  core::ActiveSpec s;
  if (isokinetic) {
    s.kind = core::ActiveKind::isokinetic;
    s.isokinetic.speed_rad_s = 10.0 * kDeg;
    s.isokinetic.positive_rad = 8.0 * kDeg;
    s.isokinetic.negative_rad = 8.0 * kDeg;
    s.isokinetic.repetitions = 1;
  } else {
    s.kind = core::ActiveKind::isometric;
    s.isometric.angle_rad = 5.0 * kDeg;
    s.isometric.contractions_per_direction = 1;
    s.isometric.contraction_s = 3.0;
    s.isometric.rest_s = 2.0;
  }
  s.torque_limit_nm = 60.0;
  return s;
}

class RestlessPatient : public ActiveResults, public ::testing::WithParamInterface<bool> {};

TEST_P(RestlessPatient, PushingThroughEveryWindowOfTheZeroStopsTheSessionAtNeutral) {
  const core::ActiveProgram program(program_spec(GetParam()), core::default_rom_limits(),
                                    0.5 * kDeg, 1.0 / kCycle);
  push_sinusoid_from(rig_.device(), 0.0);  // from power-on: through the zero, whatever its phase
  start(program);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::stopped) << "refused, not completed";
  EXPECT_TRUE(last_.not_at_rest) << "the record says why";
  EXPECT_TRUE(results_.empty()) << "no contraction or stroke scored on a wrong zero";
  const double tare_s = first(core::ActivePhase::tare);
  ASSERT_GT(tare_s, 0.0);
  EXPECT_LT(first(core::ActivePhase::stroke), 0.0);
  EXPECT_LT(first(core::ActivePhase::contraction), 0.0);
  // Tried over its windows, no longer: then back to neutral.
  const double returning_s = first(core::ActivePhase::returning);
  EXPECT_NEAR(returning_s - tare_s, core::kTareAttempts * core::kTorqueTareS, 3 * kCycle);
  EXPECT_NEAR(last_.measured_pose_rad[0], 0.0, 0.3 * kDeg) << "back at neutral";
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart) << safety::to_string(e.kind);
}

INSTANTIATE_TEST_SUITE_P(Programs, RestlessPatient, ::testing::Bool(), [](const auto& info) {
  return std::string(info.param ? "isokinetic" : "isometric");
});

TEST_F(ActiveResults, APushDuringTheZeroIsRetakenAndThePeaksAreThePatientsWithin5Percent) {
  const core::ActiveProgram program(program_spec(false), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::tare) < 0; ++k)
    run_program(kCycle);
  const double tare_s = first(core::ActivePhase::tare);
  ASSERT_GT(tare_s, 0.0);
  // The patient pushes 12 N·m during the zero's first window (0.8 s, rising and falling over
  // 0.3 s), then relaxes.
  push_in_contractions(12.0, tare_s, 0.8, 60.0, 0);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  const double t0 = first(core::ActivePhase::contraction);
  ASSERT_GT(t0, 0.0) << "the zero was retaken: " << static_cast<int>(last_.state);
  EXPECT_GE(t0 - tare_s, 2 * core::kTorqueTareS - 2 * kCycle) << "a second window";
  EXPECT_LE(t0 - tare_s, 2 * core::kTorqueTareS + 2 * kCycle) << "and no more";
  // Then 12 N·m in each direction asked, as the count goes (3 s on, 2 s rest).
  push_in_contractions(12.0, t0 + 0.2, 2.6, 2.4, 1);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  EXPECT_FALSE(last_.not_at_rest);
  ASSERT_EQ(results_.size(), 2U);
  for (std::size_t i = 0; i < results_.size(); ++i) {
    const double start_s = t0 + static_cast<double>(i) * 5.0;
    const double simulated = delivered_peak(start_s, start_s + 3.0, results_[i].sign);
    EXPECT_NEAR(simulated, 12.0, 0.01) << "the patient pushed 12 N·m";
    EXPECT_NEAR(results_[i].peak_nm, simulated, 0.05 * simulated) << "contraction " << i;
  }
}

}  // namespace
}  // namespace ankle::control::test_engine
