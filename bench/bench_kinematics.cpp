// kinematics/*: IK of three legs, IK with the analytic Jacobian, FK from home.
#include <benchmark/benchmark.h>

#include <array>
#include <random>

#include "ankle/core/kinematics.hpp"

namespace {

using namespace ankle::core;

// A fixed set of reachable-looking poses so the branch predictor sees variety.
std::array<Pose, 64> poses() {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::array<Pose, 64> out;
  for (auto& p : out)
    p = Pose(u(rng), 0.5 * u(rng), u(rng));
  return out;
}

void kinematics_ik(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.inverse(ps[i++ & 63]));
  }
}
BENCHMARK(kinematics_ik)->Name("kinematics/ik");

void kinematics_ik_jacobian(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  Mat3 jacobian;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.inverse(ps[i++ & 63], jacobian));
    benchmark::DoNotOptimize(jacobian);
  }
}
BENCHMARK(kinematics_ik_jacobian)->Name("kinematics/ik_jacobian");

void kinematics_fk(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  std::array<Vec3, 64> targets;
  const auto ps = poses();
  for (std::size_t k = 0; k < 64; ++k)
    targets[k] = kin.inverse(ps[k]).displacement_m;
  std::size_t i = 0;
  int iterations = 0;
  for (auto _ : state) {
    const FkResult r = kin.forward(targets[i++ & 63]);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["newton_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}
BENCHMARK(kinematics_fk)->Name("kinematics/fk");

}  // namespace
