// The robot's resend schedule of its outbox records (server/dds/src/resend_schedule.hpp) on a
// clock of the test's own: a record never acknowledged is due again after 3 s, then 6, 12, 24,
// 48 and 60 s (the cap), each from its last send; acknowledged records leave the schedule; the
// service back (acknowledgements after a silence, a new match) starts the intervals again.
#include "resend_schedule.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <vector>

namespace {

using ankle::dds::ResendSchedule;
using std::chrono::milliseconds;
using std::chrono::seconds;

/// The times (from t0) at which a record sent at t0 and never acknowledged is sent again, when
/// the publisher looks every 250 ms for `span`.
std::vector<double> resend_times(ResendSchedule& schedule, ResendSchedule::Clock::time_point t0,
                                 ResendSchedule::Clock::duration span) {
  std::vector<double> times;
  for (auto now = t0; now <= t0 + span; now += milliseconds(250))
    if (schedule.due(1, now)) {
      schedule.sent(1, now);
      times.push_back(std::chrono::duration<double>(now - t0).count());
    }
  return times;
}

TEST(ResendSchedule, AnUnacknowledgedRecordIsSentAgainAtDoublingIntervalsUpToTheCap) {
  ResendSchedule schedule;
  const auto t0 = ResendSchedule::Clock::time_point{} + seconds(1000);
  schedule.sent(1, t0);
  EXPECT_FALSE(schedule.due(1, t0 + milliseconds(2999)));
  // 3, then +6, +12, +24, +48, and +60 from then on.
  EXPECT_EQ(resend_times(schedule, t0, seconds(280)),
            (std::vector<double>{3, 9, 21, 45, 93, 153, 213, 273}));
  EXPECT_EQ(schedule.interval(1), seconds(60));
}

TEST(ResendSchedule, ARecordNeverSentByThisProcessIsDueAtOnce) {
  ResendSchedule schedule;
  const auto now = ResendSchedule::Clock::time_point{} + seconds(5);
  EXPECT_TRUE(schedule.due(7, now));  // kept in the store from before a restart
  schedule.sent(7, now);
  EXPECT_FALSE(schedule.due(7, now + seconds(1)));
  EXPECT_EQ(schedule.interval(7), seconds(3));
}

TEST(ResendSchedule, AcknowledgedRecordsLeaveItAndTheOthersKeepTheirIntervals) {
  ResendSchedule schedule;
  const auto t0 = ResendSchedule::Clock::time_point{} + seconds(100);
  for (std::int64_t seq = 1; seq <= 5; ++seq)
    schedule.sent(seq, t0);
  schedule.sent(4, t0 + seconds(3));  // resent once: 6 s now
  schedule.forget_before(3);          // 1 and 2 acknowledged: the outbox's oldest is 3
  EXPECT_EQ(schedule.size(), 3U);
  EXPECT_TRUE(schedule.due(1, t0));  // unknown again: were it still in the outbox, it is sent
  EXPECT_EQ(schedule.interval(4), seconds(6));
  EXPECT_FALSE(schedule.due(4, t0 + seconds(8)));
  EXPECT_TRUE(schedule.due(4, t0 + seconds(9)));
  schedule.forget_all();
  EXPECT_EQ(schedule.size(), 0U);
}

TEST(ResendSchedule, TheServiceBackStartsTheIntervalsAgainFromTheLastSend) {
  ResendSchedule schedule;
  const auto t0 = ResendSchedule::Clock::time_point{} + seconds(100);
  schedule.sent(1, t0);
  EXPECT_EQ(resend_times(schedule, t0, seconds(50)), (std::vector<double>{3, 9, 21, 45}));
  // Last sent at t0+45 s with 48 s to wait; the service comes back at t0+50 s.
  EXPECT_FALSE(schedule.due(1, t0 + seconds(50)));
  schedule.restart_intervals();
  EXPECT_TRUE(schedule.due(1, t0 + seconds(50)));
  schedule.sent(1, t0 + seconds(50));
  EXPECT_EQ(schedule.interval(1), seconds(6));
}

}  // namespace
