// What crosses threads outside the rings, run under ThreadSanitizer: the doorbell the loop rings
// for the consumer of its rings, and the jitter histogram the loop writes while an HTTP thread
// computes its percentiles.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "ankle/rt/doorbell.hpp"
#include "ankle/rt/realtime.hpp"

namespace ankle::rt {
namespace {

using std::chrono::milliseconds;
using std::chrono::steady_clock;

TEST(Doorbell, ARingEndsTheWaitAtOnce) {
  Doorbell bell;
  std::atomic<bool> waiting{false};
  std::atomic<std::int64_t> waited_ms{-1};
  const std::uint32_t seen = bell.count();
  std::thread waiter([&] {
    waiting = true;
    const auto t0 = steady_clock::now();
    while (bell.count() == seen)  // spurious wake-ups re-check, as callers do
      bell.wait_for(seen, std::chrono::seconds(10));
    waited_ms = std::chrono::duration_cast<milliseconds>(steady_clock::now() - t0).count();
  });
  while (!waiting)
    std::this_thread::yield();
  std::this_thread::sleep_for(milliseconds(20));
  bell.ring();
  waiter.join();
  EXPECT_EQ(bell.count(), seen + 1);
  EXPECT_GE(waited_ms.load(), 0);
  EXPECT_LT(waited_ms.load(), 5000);  // woken by the ring, not by the 10 s timeout
}

TEST(Doorbell, WithoutARingTheWaitEndsAtItsTimeout) {
  Doorbell bell;
  const auto t0 = steady_clock::now();
  bell.wait_for(bell.count(), milliseconds(30));
  EXPECT_GE(steady_clock::now() - t0, milliseconds(29));
}

TEST(Doorbell, ARingBeforeTheWaitIsNotLost) {
  Doorbell bell;
  const std::uint32_t seen = bell.count();
  bell.ring();  // between reading the count and waiting: the wait must not sleep
  const auto t0 = steady_clock::now();
  bell.wait_for(seen, std::chrono::seconds(10));
  EXPECT_LT(steady_clock::now() - t0, std::chrono::seconds(5));
}

TEST(Doorbell, EveryRingOfAFastProducerIsCounted) {
  Doorbell bell;
  constexpr std::uint32_t kRings = 100000;
  std::thread producer([&] {
    for (std::uint32_t i = 0; i < kRings; ++i)
      bell.ring();
  });
  std::uint32_t seen = 0;
  while (seen != kRings) {
    bell.wait_for(seen, milliseconds(100));
    seen = bell.count();
  }
  producer.join();
  EXPECT_EQ(bell.count(), kRings);
}

TEST(JitterStats, PercentilesAreReadWhileTheLoopWrites) {
  auto stats = std::make_unique<JitterStats>();
  constexpr std::uint64_t kSamples = 200000;
  std::atomic<bool> reading{false};
  std::thread loop([&] {
    while (!reading)
      std::this_thread::yield();
    for (std::uint64_t i = 0; i < kSamples; ++i)
      stats->add(i % 2 == 0 ? 10'500 : 20'500, i % 1000 == 0);
  });
  std::uint64_t reads = 0;
  do {
    const double p50 = stats->percentile_us(0.5);
    EXPECT_TRUE(p50 == 0.0 || p50 == 11.0 || p50 == 21.0) << p50;
    ++reads;
    reading = true;
  } while (stats->count() < kSamples);
  loop.join();
  EXPECT_GT(reads, 0u);
  EXPECT_DOUBLE_EQ(stats->percentile_us(0.5), 11.0);
  EXPECT_DOUBLE_EQ(stats->percentile_us(0.99), 21.0);
  EXPECT_EQ(stats->overruns(), kSamples / 1000);
  EXPECT_DOUBLE_EQ(stats->worst_us(), 20.5);
}

}  // namespace
}  // namespace ankle::rt
