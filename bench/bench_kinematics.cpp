// kinematics/*: the project's IK (lengths only, full, with the analytic Jacobian) and FK (warm as
// the control loop calls it, cold from home, and capped: no pose), each beside the minimal
// reference IK of bench/reference_ik.hpp on the same poses, so that bench/kinematics_ratios.sh can
// report ratios taken from one run (bench/README.md).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "ankle/core/kinematics.hpp"
#include "ankle/core/units.hpp"
#include "reference_ik.hpp"

namespace {

using namespace ankle::core;

constexpr std::size_t kPoseCount = 64;
constexpr std::size_t kPoseMask = kPoseCount - 1;

// Poses spread over the device's range, so the branch predictor sees variety; the same set for
// every benchmark.
std::array<Pose, kPoseCount> poses() {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::array<Pose, kPoseCount> out;
  for (auto& p : out)
    p = Pose(u(rng), 0.5 * u(rng), u(rng));
  return out;
}

// The minimum of the repetitions: on a shared machine the fastest run is the least disturbed.
double min_of(const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
}

void register_min(benchmark::internal::Benchmark* b) {
  b->ComputeStatistics("min", min_of);
}

// The reference and the project must compute the same lengths, or the ratio compares different
// work; a mismatch fails the benchmark.
bool reference_agrees(const Kinematics& kin, const ankle::bench::ReferenceIk& reference) {
  for (const Pose& p : poses()) {
    const auto l = reference.lengths_m(p[0], p[1], p[2]);
    const Vec3 lengths = kin.inverse(p).lengths_m;
    for (int i = 0; i < kLegCount; ++i)
      if (std::abs(l[static_cast<std::size_t>(i)] - lengths[i]) > 1e-15) return false;
  }
  return true;
}

void kinematics_reference_ik(benchmark::State& state) {
  const Geometry geometry = Geometry::paper_default();
  const ankle::bench::ReferenceIk reference(geometry);
  if (!reference_agrees(Kinematics(geometry), reference)) {
    state.SkipWithError("the reference IK and Kinematics::inverse disagree");
    return;
  }
  const auto ps = poses();
  std::size_t i = 0;
  for (auto _ : state) {
    const Pose& p = ps[i++ & kPoseMask];
    benchmark::DoNotOptimize(reference.lengths_m(p[0], p[1], p[2]));
  }
}
BENCHMARK(kinematics_reference_ik)->Name("kinematics/reference_ik")->Apply(register_min);

void kinematics_ik_lengths(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.leg_lengths_m(ps[i++ & kPoseMask]));
  }
}
BENCHMARK(kinematics_ik_lengths)->Name("kinematics/ik_lengths")->Apply(register_min);

void kinematics_ik(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.inverse(ps[i++ & kPoseMask]));
  }
}
BENCHMARK(kinematics_ik)->Name("kinematics/ik")->Apply(register_min);

void kinematics_ik_jacobian(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  Mat3 jacobian;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.inverse(ps[i++ & kPoseMask], jacobian));
    benchmark::DoNotOptimize(jacobian);
  }
}
BENCHMARK(kinematics_ik_jacobian)->Name("kinematics/ik_jacobian")->Apply(register_min);

// One FK call per iteration over the 64 poses; `guess` gives the initial guess for a pose.
template <typename Guess>
void run_fk(benchmark::State& state, Guess guess) {
  const Kinematics kin(Geometry::paper_default());
  const auto ps = poses();
  std::array<Vec3, kPoseCount> targets;
  std::array<FkOptions, kPoseCount> options;
  for (std::size_t k = 0; k < kPoseCount; ++k) {
    targets[k] = kin.inverse(ps[k]).displacement_m;
    options[k].initial_guess = guess(ps[k]);
  }
  std::size_t i = 0;
  int iterations = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & kPoseMask;
    const FkResult r = kin.forward(targets[k], options[k]);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["newton_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}

// As the control loop uses it: the guess is the last cycle's pose, one 500 Hz cycle (2 ms) at
// 30 °/s on every axis before the pose sought (signs at random).
void kinematics_fk_warm(benchmark::State& state) {
  std::mt19937_64 rng(7);
  std::bernoulli_distribution sign(0.5);
  const double step_rad = deg_to_rad(30.0) * 0.002;
  run_fk(state, [&](const Pose& p) {
    Pose previous = p;
    for (int axis = 0; axis < 3; ++axis)
      previous[axis] += sign(rng) ? step_rad : -step_rad;
    return previous;
  });
}
BENCHMARK(kinematics_fk_warm)->Name("kinematics/fk_warm")->Apply(register_min);

// From home, as a first reading or a tool does.
void kinematics_fk_cold(benchmark::State& state) {
  run_fk(state, [](const Pose&) { return Pose(Pose::Zero()); });
}
BENCHMARK(kinematics_fk_cold)->Name("kinematics/fk_cold")->Apply(register_min);

// The worst case the iteration cap bounds: lengths within the stroke that no pose has, from
// home, all FkOptions::max_iterations steps taken (not_converged).
void kinematics_fk_capped(benchmark::State& state) {
  const Kinematics kin(Geometry::paper_default());
  const Vec3 no_pose(-0.1, -0.1, -0.1);
  int iterations = 0;
  for (auto _ : state) {
    const FkResult r = kin.forward(no_pose);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["newton_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}
BENCHMARK(kinematics_fk_capped)->Name("kinematics/fk_capped")->Apply(register_min);

}  // namespace
