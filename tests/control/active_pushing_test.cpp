// Isometric and isokinetic programs against a simulated patient who pushes all the time (a
// 0.25 Hz sinusoid of 12 N·m, as web.active's [device.sim_patient]; issue 27's adversarial
// pass) once relaxed for the program's zero (tests/control/active_rest_test.cpp has the patient
// who does not relax): an isokinetic session at 10 °/s completes at its set speed, and a drive that
// runs away (sim wrong-setpoint, on each leg) is still stopped as a runaway within 150 ms. The
// runaway watched the program's axis alone before, so a leg running away was stopped only by the
// speed or tracking bound, 150-220 ms later (docs/safety.md, "Active programs"); a 30 ms stall of
// the host mid-stroke is no runaway.
#include <array>
#include <cmath>
#include <string>
#include <tuple>

#include "active_fixture.hpp"
#include "ankle/core/active_program.hpp"

namespace ankle::control::test_engine {
namespace {

/// Isokinetic at `speed_deg_s` from −`negative_deg` to `positive_deg`, 0.5 s rest.
core::ActiveSpec isokinetic_between(double speed_deg_s, double positive_deg, double negative_deg,
                                    core::Contraction negative = core::Contraction::concentric) {
  core::ActiveSpec s;
  s.kind = core::ActiveKind::isokinetic;
  s.isokinetic.speed_rad_s = speed_deg_s * kDeg;
  s.isokinetic.positive_rad = positive_deg * kDeg;
  s.isokinetic.negative_rad = negative_deg * kDeg;
  s.isokinetic.rest_s = 0.5;
  s.isokinetic.negative_stroke = negative;
  return s;
}

core::ActiveSpec isokinetic_at_10(core::Contraction negative) {
  return isokinetic_between(10.0, 8.0, 8.0, negative);
}

core::ActiveSpec isometric_at_5() {
  core::ActiveSpec s;
  s.kind = core::ActiveKind::isometric;
  s.isometric.angle_rad = 5.0 * kDeg;
  s.isometric.contractions_per_direction = 1;
  s.isometric.contraction_s = 3.0;
  s.isometric.rest_s = 1.0;
  return s;
}

class PushingPatient : public ActiveResults,
                       public ::testing::WithParamInterface<core::Contraction> {};

TEST_P(PushingPatient, CompletesAnIsokineticSessionAt10DegPerSecondAtItsSetSpeed) {
  const core::ActiveProgram program(isokinetic_at_10(GetParam()), core::default_rom_limits(),
                                    0.5 * kDeg, 1.0 / kCycle);
  push_sinusoid(rig_.device(), 12.0, 0.25);
  start(program);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed) << "no stop on a push within the bounds";
  ASSERT_EQ(results_.size(), 6U);
  const double v = 10.0 * kDeg;
  double largest = 0.0;
  for (const core::ActiveResult& r : results_) {
    EXPECT_NEAR(r.mean_speed_rad_s, v, 0.05 * v) << "stroke " << r.index << " sign " << r.sign;
    largest = std::max(largest, std::abs(r.peak_nm));
  }
  EXPECT_GT(largest, 5.0) << "the patient pushed";
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart) << safety::to_string(e.kind);
}

INSTANTIATE_TEST_SUITE_P(Strokes, PushingPatient,
                         ::testing::Values(core::Contraction::concentric,
                                           core::Contraction::eccentric),
                         [](const auto& info) { return std::string(core::to_string(info.param)); });

TEST_F(ActiveResults, AHostStallOf30MsMidStrokeIsNoRunaway) {
  // The loop stalls (a loaded host): the drives hold their last target meanwhile, the foot
  // brakes and catches up after it. With the runaway's model blind to the held target this
  // stopped the stroke as a runaway (api.active_pushing did so on a loaded machine).
  const core::ActiveProgram program(isokinetic_at_10(core::Contraction::concentric),
                                    core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  push_sinusoid(rig_.device(), 12.0, 0.25);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::stroke) < 0; ++k)
    run_program(kCycle);
  run_program(0.5);
  ASSERT_EQ(last_.state, SessionState::running);
  rig_.advance(0.030);
  rig_.step_device();
  run_program(1.0);
  EXPECT_EQ(last_.state, SessionState::running);
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart) << safety::to_string(e.kind);
}

/// (program, the drive that runs away)
class RunawayWhilePushing : public ActiveResults,
                            public ::testing::WithParamInterface<std::tuple<bool, int>> {};

TEST_P(RunawayWhilePushing, ADriveFollowingAWrongSetpointIsARunawayWithin150Ms) {
  const auto [isokinetic, node] = GetParam();
  const core::ActiveProgram program(
      isokinetic ? isokinetic_at_10(core::Contraction::concentric) : isometric_at_5(),
      core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  push_sinusoid(rig_.device(), 12.0, 0.25);
  start(program);
  const core::ActivePhase phase =
      isokinetic ? core::ActivePhase::stroke : core::ActivePhase::contraction;
  for (int k = 0; k < 20000 && first(phase) < 0; ++k)
    run_program(kCycle);
  ASSERT_GT(first(phase), 0.0);
  run_program(0.5);  // mid-stroke, mid-push
  ASSERT_EQ(last_.state, SessionState::running);
  const double at = rig_.now_s();
  rig_.device().inject({sim::FaultKind::wrong_setpoint, static_cast<std::uint8_t>(node), at});
  run_program(1.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  const safety::SafetyEvent* stop = nullptr;
  for (const safety::SafetyEvent& e : safety_)
    if (e.kind != safety::Hazard::restart && stop == nullptr) stop = &e;
  ASSERT_NE(stop, nullptr);
  EXPECT_EQ(stop->kind, safety::Hazard::runaway) << safety::to_string(stop->kind);
  EXPECT_GT(stop->t_s, at) << "nothing before the fault";
  EXPECT_LE(stop->t_s - at, 0.150) << "stated: within 150 ms of a leg's drift at 0.2 m/s²";
}

INSTANTIATE_TEST_SUITE_P(Legs, RunawayWhilePushing,
                         ::testing::Combine(::testing::Bool(), ::testing::Values(1, 2, 3)),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "isokinetic"
                                                                      : "isometric") +
                                  "_leg" + std::to_string(std::get<1>(info.param));
                         });

}  // namespace
}  // namespace ankle::control::test_engine

namespace ankle::control::test_engine {
namespace {

/// Isokinetic at its maximum speed (25 °/s, the admittance's bound: docs/training-modes.md) with a
/// patient who pushes, the host stalling the loop for `GetParam()` ms every 0.4 s (the drives hold
/// their last target meanwhile, the motion restarts from rest after each): the strokes complete
/// with no safety event up to 80 ms. Longer, the nodes' heartbeat consumer (150 ms, from the
/// master's last heartbeat) stops the drives as `master_loss`, as real drives would.
class StallAtTheMaximumSpeed : public ActiveResults, public ::testing::WithParamInterface<int> {};

TEST_P(StallAtTheMaximumSpeed, IsNoHazard) {
  core::ActiveSpec s = isokinetic_between(25.0, 18.0, 12.0);
  s.isokinetic.repetitions = 2;
  const core::ActiveProgram program(s, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  push_sinusoid(rig_.device(), 12.0, 0.25);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::stroke) < 0; ++k)
    run_program(kCycle);
  ASSERT_GT(first(core::ActivePhase::stroke), 0.0);
  for (int i = 0; i < 12 && !is_terminal(last_.state); ++i) {
    run_program(0.4);
    rig_.advance(GetParam() * 1e-3);
    rig_.step_device();
  }
  run_program(20.0);
  EXPECT_EQ(last_.state, SessionState::completed);
  for (const safety::SafetyEvent& e : safety_)
    EXPECT_EQ(e.kind, safety::Hazard::restart)
        << safety::to_string(e.kind) << ": " << e.value << " against " << e.limit;
}

INSTANTIATE_TEST_SUITE_P(StallMs, StallAtTheMaximumSpeed, ::testing::Values(10, 24, 50, 80));

}  // namespace
}  // namespace ankle::control::test_engine
