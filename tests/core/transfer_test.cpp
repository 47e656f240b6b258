// Point-to-point transfers: exact end points, continuity with a moving start, and the speed
// and acceleration bounds over random starts (fixed seed, explicit tolerances).
#include "ankle/core/transfer.hpp"

#include <gtest/gtest.h>

#include <random>

#include "support/alloc_counter.hpp"

namespace ankle::core {
namespace {

TEST(Transfer, StartsWhereAskedAndEndsAtRestOnTheTarget) {
  TransferState start;
  start.pose = Pose(0.2, -0.1, 0.05);
  start.rate_rad_s = Vec3(0.05, 0.0, -0.02);
  start.accel_rad_s2 = Vec3(-0.1, 0.0, 0.0);
  const Transfer t = Transfer::plan(start, Pose::Zero(), TransferLimits{});
  const TransferState s0 = t.sample(0.0);
  EXPECT_LT((s0.pose - start.pose).norm(), 1e-12);
  EXPECT_LT((s0.rate_rad_s - start.rate_rad_s).norm(), 1e-12);
  // Braking starts at once: the start's acceleration is not continued.
  EXPECT_LT(s0.accel_rad_s2.norm(), 1e-12);
  const TransferState end = t.sample(t.duration_s());
  EXPECT_LT(end.pose.norm(), 1e-12);
  EXPECT_LT(end.rate_rad_s.norm(), 1e-12);
  EXPECT_LT(end.accel_rad_s2.norm(), 1e-12);
  EXPECT_LT((t.sample(t.duration_s() + 5.0).pose).norm(), 1e-12) << "clamped after the end";
}

TEST(Transfer, RandomStartsStayWithinTheBounds) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> pose(-0.5, 0.5), rate(-0.05, 0.05), accel(-0.1, 0.1);
  const TransferLimits limits;
  for (int k = 0; k < 500; ++k) {
    TransferState start;
    start.pose = Pose(pose(rng), pose(rng), pose(rng));
    start.rate_rad_s = Vec3(rate(rng), rate(rng), rate(rng));
    start.accel_rad_s2 = Vec3(accel(rng), accel(rng), accel(rng));
    const Pose target(pose(rng) / 2, 0.0, pose(rng) / 2);
    const Transfer t = Transfer::plan(start, target, limits);
    ASSERT_GE(t.duration_s(), limits.min_duration_s);
    ASSERT_LT(t.duration_s(), 60.0);
    for (int i = 0; i <= 1000; ++i) {
      const TransferState s = t.sample(t.duration_s() * i / 1000.0);
      ASSERT_LE(s.rate_rad_s.cwiseAbs().maxCoeff(), limits.rate_rad_s * (1 + 1e-9)) << k;
      ASSERT_LE(s.accel_rad_s2.cwiseAbs().maxCoeff(), limits.accel_rad_s2 * (1 + 1e-9)) << k;
    }
    EXPECT_LT((t.sample(t.duration_s()).pose - target).norm(), 1e-12);
  }
}

TEST(Transfer, AFastStartIsBrakedNotCarriedAway) {
  // Moving away from the target at the speed limit (the case that once ran off to 30 °/s).
  TransferState start;
  start.pose = Pose(-0.02, 0.0, 0.0);
  start.rate_rad_s = Vec3(-0.17, 0.0, 0.0);
  start.accel_rad_s2 = Vec3(-0.3, 0.0, 0.0);
  const TransferLimits limits;
  const Transfer t = Transfer::plan(start, Pose::Zero(), limits);
  double farthest = 0.0;
  for (int i = 0; i <= 1000; ++i) {
    const TransferState s = t.sample(t.duration_s() * i / 1000.0);
    farthest = std::min(farthest, s.pose[0]);
    ASSERT_LE(std::abs(s.rate_rad_s[0]), 0.17 + 1e-12);
    ASSERT_LE(std::abs(s.accel_rad_s2[0]), limits.accel_rad_s2 + 1e-12);
  }
  // Braking from 0.17 rad/s at ≤ 0.35 rad/s² takes ≤ 0.1 rad beyond the start.
  EXPECT_GT(farthest, -0.02 - 0.17 * 0.17 * 3.1416 / (4 * limits.accel_rad_s2) - 1e-9);
  EXPECT_LT(t.duration_s(), 5.0);
}

TEST(Transfer, AZeroMoveIsImmediate) {
  const Transfer t = Transfer::plan(TransferState{}, Pose::Zero(), TransferLimits{});
  EXPECT_DOUBLE_EQ(t.duration_s(), TransferLimits{}.min_duration_s);
  EXPECT_EQ(t.sample(0.1).pose, Pose::Zero());
}

TEST(Transfer, PlanningAndSamplingAllocateNothing) {
  TransferState start;
  start.pose = Pose(0.3, 0.0, 0.0);
  const test::AllocationScope scope;
  const Transfer t = Transfer::plan(start, Pose::Zero(), TransferLimits{});
  double sum = 0.0;
  for (int i = 0; i < 100; ++i)
    sum += t.sample(i * 0.01).pose[0];
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(sum, 0.0);
}

}  // namespace
}  // namespace ankle::core
