// The clinic's hybrid logical clock (core/hlc.hpp): stamps only grow, on this robot whatever
// its wall clock does, and after a stamp seen from another robot.
#include "ankle/core/hlc.hpp"

#include <gtest/gtest.h>

namespace ankle::core {
namespace {

const std::string kA = "aaaaaaaa-0000-4000-8000-000000000000";
const std::string kB = "bbbbbbbb-0000-4000-8000-000000000000";

TEST(Hlc, FollowsTheWallClockWhileItMovesOn) {
  const Hlc first = hlc_tick({}, 1000, kA);
  EXPECT_EQ(first, (Hlc{1000, 0, kA}));
  EXPECT_EQ(hlc_tick(first, 1005, kA), (Hlc{1005, 0, kA}));
}

TEST(Hlc, CountsChangesInOneMillisecondAndWhileTheWallClockGoesBack) {
  const Hlc first = hlc_tick({}, 1000, kA);
  const Hlc same_ms = hlc_tick(first, 1000, kA);
  const Hlc clock_set_back = hlc_tick(same_ms, 400, kA);
  EXPECT_LT(first, same_ms);
  EXPECT_LT(same_ms, clock_set_back);
  EXPECT_EQ(clock_set_back, (Hlc{1000, 2, kA}));
}

TEST(Hlc, AChangeAfterOneSeenIsLaterThanItEvenWithASlowWallClock) {
  const Hlc on_b = hlc_tick({}, 50'000, kB);  // robot B's wall clock runs ahead
  const Hlc a_state = hlc_receive(hlc_tick({}, 1000, kA), on_b, 1001, kA);
  const Hlc next_on_a = hlc_tick(a_state, 1002, kA);
  EXPECT_GT(next_on_a, on_b);
  EXPECT_EQ(next_on_a.physical_ms, 50'000);
}

TEST(Hlc, TheInstanceBreaksATieOfTimeAndCounter) {
  EXPECT_LT((Hlc{7, 1, kA}), (Hlc{7, 1, kB}));
  EXPECT_LT((Hlc{7, 1, kB}), (Hlc{7, 2, kA}));
  EXPECT_LT((Hlc{7, 9, kB}), (Hlc{8, 0, kA}));
}

TEST(Hlc, ReceivingTakesTheLargerCounterOfEqualTimes) {
  EXPECT_EQ(hlc_receive(Hlc{10, 3, kA}, Hlc{10, 5, kB}, 2, kA), (Hlc{10, 6, kA}));
  EXPECT_EQ(hlc_receive(Hlc{10, 3, kA}, Hlc{9, 5, kB}, 2, kA), (Hlc{10, 4, kA}));
  EXPECT_EQ(hlc_receive(Hlc{8, 3, kA}, Hlc{9, 5, kB}, 2, kA), (Hlc{9, 6, kA}));
  EXPECT_EQ(hlc_receive(Hlc{8, 3, kA}, Hlc{9, 5, kB}, 20, kA), (Hlc{20, 0, kA}));
}

}  // namespace
}  // namespace ankle::core
