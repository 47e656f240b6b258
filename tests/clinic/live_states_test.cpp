// A robot's heartbeats to its live state (server/clinic/src/live_states.hpp): written at most
// every 5 s while online, offline once silent beyond the timeout and since its last heartbeat,
// said once, online again at its next heartbeat; a late heartbeat never moves it back in time.
#include "live_states.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace ankle::clinic {
namespace {

using Clock = LiveStates::Clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

const Clock::time_point t0 = Clock::time_point(seconds(1'800'000'000));

std::vector<std::int64_t> devices(const std::vector<LiveStates::LastHeartbeat>& list) {
  std::vector<std::int64_t> ids;
  for (const auto& r : list)
    ids.push_back(r.device);
  return ids;
}

TEST(LiveStates, HeartbeatsAreWrittenFirstThenAtMostEveryFiveSeconds) {
  LiveStates live(seconds(10));
  EXPECT_TRUE(live.heartbeat(1, t0));
  EXPECT_FALSE(live.heartbeat(1, t0 + milliseconds(500)));
  EXPECT_FALSE(live.heartbeat(1, t0 + milliseconds(4999)));
  EXPECT_TRUE(live.heartbeat(1, t0 + seconds(5)));
  EXPECT_TRUE(live.heartbeat(2, t0 + seconds(5)));  // each robot its own
  EXPECT_FALSE(live.heartbeat(1, t0 + milliseconds(5500)));
  // The newest unwritten arrival is what a service stopping writes.
  const auto unwritten = live.unwritten();
  ASSERT_EQ(unwritten.size(), 1U);
  EXPECT_EQ(unwritten[0].device, 1);
  EXPECT_EQ(unwritten[0].last_heartbeat, t0 + milliseconds(5500));
}

TEST(LiveStates, ASilentRobotIsOfflineSinceItsLastHeartbeatOnceTheTimeoutHasPassed) {
  LiveStates live(seconds(3));
  ASSERT_TRUE(live.heartbeat(1, t0));
  ASSERT_FALSE(live.heartbeat(1, t0 + milliseconds(1500)));
  ASSERT_TRUE(live.heartbeat(2, t0 + seconds(4)));
  EXPECT_TRUE(live.gone_silent(t0 + milliseconds(4500)).empty());  // 3 s after 1.5 s: not yet
  const auto silent = live.gone_silent(t0 + milliseconds(4600));
  ASSERT_EQ(silent.size(), 1U);
  EXPECT_EQ(silent[0].device, 1);
  EXPECT_EQ(silent[0].last_heartbeat, t0 + milliseconds(1500));  // not the one written at t0
  EXPECT_TRUE(live.gone_silent(t0 + seconds(5)).empty());        // said once
  // An offline robot's last heartbeat is written already, with its offline_since.
  EXPECT_EQ(devices(live.unwritten()), std::vector<std::int64_t>{});
  // Its next heartbeat is written at once: it is online again.
  EXPECT_TRUE(live.heartbeat(1, t0 + seconds(6)));
  EXPECT_EQ(devices(live.gone_silent(t0 + seconds(8))), std::vector<std::int64_t>{2});
}

TEST(LiveStates, AHeartbeatWrittenLateNeverMovesTheRobotBackInTime) {
  LiveStates live(seconds(3));
  ASSERT_TRUE(live.heartbeat(1, t0 + seconds(10)));
  EXPECT_FALSE(live.heartbeat(1, t0 + seconds(2)));
  const auto silent = live.gone_silent(t0 + seconds(14));
  ASSERT_EQ(silent.size(), 1U);
  EXPECT_EQ(silent[0].last_heartbeat, t0 + seconds(10));
}

TEST(LiveStates, ARobotSeededOnlineIsTimedFromTheServicesStart) {
  LiveStates live(seconds(3));
  // Its last heartbeat an hour ago, the service started at t0: offline only 3 s after t0, and
  // since that old heartbeat.
  live.seed(7, t0 - std::chrono::hours(1), t0);
  EXPECT_TRUE(live.gone_silent(t0 + seconds(2)).empty());
  EXPECT_TRUE(live.unwritten().empty());  // that heartbeat is the database's own
  const auto silent = live.gone_silent(t0 + seconds(4));
  ASSERT_EQ(silent.size(), 1U);
  EXPECT_EQ(silent[0].device, 7);
  EXPECT_EQ(silent[0].last_heartbeat, t0 - std::chrono::hours(1));
  // Were it to beat, it would be written at once.
  EXPECT_TRUE(live.heartbeat(7, t0 + seconds(5)));
}

}  // namespace
}  // namespace ankle::clinic
