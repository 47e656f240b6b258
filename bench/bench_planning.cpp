// planning/*: one control-loop sample (plan + IK), a whole-plan metrics pass, drive fits.
#include <benchmark/benchmark.h>

#include "ankle/core/drive_fit.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/plan.hpp"

namespace {

using namespace ankle::core;

Plan long_plan(ProfileKind kind) {
  PlanSpec s = *preset("paper");
  s.profile = kind;
  s.cycles = 100;  // the lookup is O(log excursions): measure it on a realistic session
  return Plan(s);
}

void planning_sample(benchmark::State& state) {
  const Plan plan = long_plan(static_cast<ProfileKind>(state.range(0)));
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(plan.sample(t));
    t += 0.002;
    if (t > plan.duration_s()) t = 0.0;
  }
  state.SetLabel(std::string(to_string(plan.spec().profile)));
}
BENCHMARK(planning_sample)->Name("planning/sample")->DenseRange(0, 4);

void planning_sample_ik(benchmark::State& state) {
  const Plan plan = long_plan(ProfileKind::blended);
  const Kinematics kin(Geometry::paper_default());
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sample_trajectory(plan, kin, t));
    t += 0.002;
    if (t > plan.duration_s()) t = 0.0;
  }
}
BENCHMARK(planning_sample_ik)->Name("planning/sample_ik");

void planning_metrics(benchmark::State& state) {
  const Plan plan(*preset("paper"));
  const Kinematics kin(Geometry::paper_default());
  const MotionSeries s = sample_plan(plan, 500.0);
  for (auto _ : state)
    benchmark::DoNotOptimize(compute_metrics(s, plan, kin));
  state.SetLabel("one 28 s cycle at 500 Hz");
}
BENCHMARK(planning_metrics)->Name("planning/metrics")->Unit(benchmark::kMillisecond);

void planning_fit(benchmark::State& state) {
  const Plan plan(*preset("paper"));
  const Kinematics kin(Geometry::paper_default());
  FitOptions o;
  o.continuity = state.range(0) == 0 ? Continuity::c1 : Continuity::none;
  for (auto _ : state)
    benchmark::DoNotOptimize(fit_drive_functions(plan, kin, o));
  state.SetLabel(state.range(0) == 0 ? "6x2 c1" : "6x2 none");
}
BENCHMARK(planning_fit)->Name("planning/fit")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
