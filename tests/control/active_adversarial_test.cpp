// Issue 27's adversarial pass on the engine (docs/training-modes.md, docs/safety.md): a load cell
// stuck mid-contraction in isometric, where the angle is held and the legs do not move. The
// supervisor sees it by the leg's drive's own effort (torque actual 0x6077 in TPDO2): the reading
// stands still while the effort moves SafetyLimits::stuck_effort_n away from its value at the
// freeze. Until 2026-12-25 only the leg's motion (2 mm) could show it: it was caught on the way
// back to neutral, 2.5 s later, and both contractions were scored on the frozen reading.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "active_fixture.hpp"

namespace ankle::control::test_engine {
namespace {

TEST_F(ActiveResults, ALoadCellStuckMidContractionIsStoppedWhileTheAngleIsHeld) {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::isometric;
  spec.isometric.angle_rad = 5.0 * kDeg;
  spec.isometric.contractions_per_direction = 2;
  spec.isometric.contraction_s = 3.0;
  spec.isometric.rest_s = 2.0;
  spec.isometric.directions = core::AssessmentDirections::positive;
  spec.torque_limit_nm = 60.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  const double t0 = first(core::ActivePhase::contraction);
  ASSERT_GT(t0, 0.0);
  // 20 N·m in each contraction, rising over 0.3 s from 0.2 s in; the cell of leg 2 sticks
  // 0.4 s into the first, mid-rise.
  push_in_contractions(20.0, t0 + 0.2, 2.6, 2.4, 2);
  run_program(0.4);
  const double at = rig_.now_s();
  rig_.device().inject({sim::FaultKind::load_stuck, 2, at});
  // Cycle by cycle, the drive's effort as the master reads it: when it has left its value at
  // the freeze by the bound.
  const double bound_n = supervisor_.limits().stuck_effort_n;
  double effort_at_freeze_n = std::numeric_limits<double>::quiet_NaN(), departed_s = -1.0;
  for (double t = 0; t < program.max_duration_s() && !is_terminal(last_.state); t += kCycle) {
    one_cycle(true);
    const double effort_n = rig_.master().drive(1).effort_n();
    if (std::isnan(effort_at_freeze_n)) effort_at_freeze_n = effort_n;
    if (departed_s < 0.0 && std::abs(effort_n - effort_at_freeze_n) > bound_n)
      departed_s = rig_.now_s();
  }
  ASSERT_EQ(last_.state, SessionState::aborted);
  double stuck = -1.0;
  for (const safety::SafetyEvent& e : safety_)
    if (e.kind == safety::Hazard::load_cell_stuck && stuck < 0.0) {
      stuck = e.t_s;
      EXPECT_EQ(e.leg, 1);
      EXPECT_EQ(e.quantity, safety::Quantity::force_n) << "seen by the effort, not the motion";
    }
  ASSERT_GT(stuck, at);
  EXPECT_LT(first(core::ActivePhase::returning), 0.0) << "stopped while the angle was held";
  ASSERT_GT(departed_s, 0.0);
  // Its latency: kStuckEffortCycles cycles once the drive's effort is beyond the bound, and a
  // cycle for the TPDO that carries it.
  EXPECT_GE(stuck, departed_s - kCycle);
  EXPECT_LE(stuck - departed_s, (safety::kStuckEffortCycles + 1) * kCycle);
  // Within the first contraction (it ends 2.8 s after t0): the patient relaxing is what the
  // effort shows, and no contraction is scored on the frozen reading.
  EXPECT_LT(stuck, t0 + 0.2 + 2.6 + 0.3);
  EXPECT_TRUE(results_.empty()) << results_.size() << " contraction(s) scored, the first peak "
                                << (results_.empty() ? 0.0 : results_[0].peak_nm) << " N·m";
}

}  // namespace
}  // namespace ankle::control::test_engine
