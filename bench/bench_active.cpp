// The admittance modes' cost per control cycle (bench/README.md, "Active modes"): one
// ActiveMotion step in the interactive phase — the patient's torque estimate (the legs' torque on
// the foot, Jᵀf, comes in computed, as the engine computes it every cycle for every session; less
// the passive curve and the offset, filtered), the admittance, its passivity observer and the
// scoring — for isotonic and assist-as-needed. Target ≤ 20 µs per cycle (issue 27); the whole
// cycle with these modes in the loop: ankle-loop-bench --mode.
#include <benchmark/benchmark.h>

#include <cmath>

#include "ankle/core/active_motion.hpp"
#include "ankle/core/limits.hpp"

namespace {

using namespace ankle::core;

ActiveSpec spec_of(ActiveKind kind) {
  ActiveSpec s;
  s.kind = kind;
  if (kind == ActiveKind::assist_as_needed) {
    s.assist.plan = *preset("paper");
    s.assist.plan.amplitude_rad = deg_to_rad(15.0);
    s.assist.plan.cycles = 50;
  }
  return s;
}

void run(benchmark::State& state, ActiveKind kind) {
  const ActiveProgram program(spec_of(kind), default_rom_limits(), deg_to_rad(0.5), 500.0);
  ActiveMotion motion(program);
  ActiveMotion::Input in;
  in.dtau_s = 0.002;
  while (motion.phase() != ActivePhase::interactive)
    (void)motion.step(in);
  double t = 0.0;
  for (auto _ : state) {
    t += 0.002;
    // A push that varies, so that no branch is always the same.
    in.held_torque_nm[0] = -8.0 * std::sin(t);
    in.measured_pose[0] = motion.step(in).setpoint.angle;
    benchmark::DoNotOptimize(in.measured_pose);
  }
}

void BM_IsotonicCycle(benchmark::State& state) {
  run(state, ActiveKind::isotonic);
}
void BM_AssistAsNeededCycle(benchmark::State& state) {
  run(state, ActiveKind::assist_as_needed);
}

}  // namespace

BENCHMARK(BM_IsotonicCycle)->Name("active/isotonic_cycle");
BENCHMARK(BM_AssistAsNeededCycle)->Name("active/assist_as_needed_cycle");
