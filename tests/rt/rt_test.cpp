// The real-time building blocks: SPSC ring semantics and a two-thread stress run, the
// periodic timer's schedule, jitter percentiles, and the SCHED_FIFO/mlockall report.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "ankle/rt/realtime.hpp"
#include "ankle/rt/spsc_ring.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::rt {
namespace {

struct Sample {
  std::uint64_t seq;
  double value;
};

TEST(SpscRing, FifoUntilFullThenRefuses) {
  SpscRing<Sample, 8> ring;
  Sample s{};
  EXPECT_FALSE(ring.try_pop(s));
  for (std::uint64_t i = 0; i < 8; ++i)
    EXPECT_TRUE(ring.try_push({i, 0.5 * i}));
  EXPECT_FALSE(ring.try_push({99, 0}));
  EXPECT_EQ(ring.size(), 8u);
  for (std::uint64_t i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring.try_pop(s));
    EXPECT_EQ(s.seq, i);
  }
  EXPECT_FALSE(ring.try_pop(s));
  EXPECT_TRUE(ring.try_push({100, 0}));  // wraps around
  ASSERT_TRUE(ring.try_pop(s));
  EXPECT_EQ(s.seq, 100u);
}

TEST(SpscRing, TwoThreadsLoseNothingAndKeepOrder) {
  SpscRing<Sample, 1024> ring;
  constexpr std::uint64_t kCount = 2'000'000;  // bounded: about a second at worst
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount;) {
      if (ring.try_push({i, static_cast<double>(i)})) ++i;
    }
  });
  std::uint64_t expected = 0;
  bool ordered = true;
  Sample s{};
  while (expected < kCount) {
    if (!ring.try_pop(s)) continue;
    ordered = ordered && s.seq == expected && s.value == static_cast<double>(expected);
    ++expected;
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(ring.size(), 0u);
}

TEST(SpscRing, PushAndPopDoNotAllocate) {
  SpscRing<Sample, 64> ring;
  Sample s{};
  const test::AllocationScope scope;
  for (std::uint64_t i = 0; i < 10000; ++i) {
    (void)ring.try_push({i, 0});
    (void)ring.try_pop(s);
  }
  EXPECT_EQ(scope.allocations(), 0u);
}

TEST(PeriodicTimer, KeepsAnAbsoluteSchedule) {
  constexpr std::int64_t period_ns = 2'000'000;  // 2 ms
  PeriodicTimer timer(period_ns);
  JitterStats stats;
  const auto t0 = std::chrono::steady_clock::now();
  timer.start();
  std::int64_t previous_deadline_ns = 0;
  for (int k = 0; k < 100; ++k) {
    const auto tick = timer.wait();
    stats.add(tick.lateness_ns, tick.overrun);
    // Absolute deadlines: each is the previous plus whole periods, whatever the work or the
    // wake-up latency was (a relative sleep would add each wake-up's lateness). Whole periods
    // more than one only after an overrun, which a loaded machine may cause.
    if (k > 0) {
      const std::int64_t step_ns = tick.deadline_ns - previous_deadline_ns;
      EXPECT_EQ(step_ns % period_ns, 0) << "tick " << k;
      EXPECT_GE(step_ns, period_ns) << "tick " << k;
    }
    previous_deadline_ns = tick.deadline_ns;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(elapsed, 0.199);
  EXPECT_EQ(stats.count(), 100u);
}

TEST(PeriodicTimer, AnOverrunSkipsAheadInsteadOfBursting) {
  PeriodicTimer timer(1'000'000);
  timer.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // miss several periods
  const auto late = timer.wait();
  EXPECT_TRUE(late.overrun);
  // Catching up with a burst would return the next few waits at once (ten waits in about
  // 5 ms); skipping ahead makes them span at least nine full periods, the first being partial
  // (a loaded machine only makes this longer).
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 10; ++k)
    (void)timer.wait();
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::microseconds(8500));
}

TEST(JitterStats, PercentilesFromTheHistogram) {
  JitterStats s;
  for (int i = 0; i < 990; ++i)
    s.add(10'500, false);  // 10.5 µs
  for (int i = 0; i < 9; ++i)
    s.add(200'000, false);  // 200 µs
  s.add(3'000'000, true);   // one 3 ms overrun
  EXPECT_DOUBLE_EQ(s.percentile_us(0.5), 11.0);
  EXPECT_DOUBLE_EQ(s.percentile_us(0.99), 11.0);
  EXPECT_DOUBLE_EQ(s.percentile_us(0.999), 201.0);
  EXPECT_DOUBLE_EQ(s.worst_us(), 3000.0);
  EXPECT_EQ(s.overruns(), 1u);
  EXPECT_EQ(s.count(), 1000u);
}

TEST(Realtime, ReportsInsteadOfFailing) {
  // As root SCHED_FIFO may be granted; in a restricted container it is refused. Both are fine,
  // but the report must say which, and why when refused.
  RealtimeReport r;
  std::thread t([&] { r = configure_realtime_thread(80, false); });
  t.join();
  EXPECT_EQ(r.priority, 80);
  EXPECT_EQ(r.sched_fifo, r.sched_error.empty()) << r.sched_error;
  EXPECT_FALSE(r.memory_locked);  // not asked for
  EXPECT_EQ(r.cpu, -1);           // not asked for
}

// ASan's mlock and mlockall do nothing; the plain build runs this (gcc says ASan by a macro,
// clang by a feature).
#if defined(__SANITIZE_ADDRESS__)
#define ANKLE_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ANKLE_TEST_ASAN 1
#endif
#endif
#ifndef ANKLE_TEST_ASAN
/// The kernel's account of the mapping that holds `address` (/proc/self/smaps), in kB.
/// (smaps' "Locked:" is a proportional share of pages other processes map too; the mapping's
/// flag says whether it is locked.)
struct Mapping {
  std::string name;
  long size_kb = -1, rss_kb = -1;
  bool locked = false;
};

Mapping mapping_of(const void* address) {
  const auto a = reinterpret_cast<std::uintptr_t>(address);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  Mapping m;
  bool inside = false;
  while (std::getline(smaps, line)) {
    unsigned long begin = 0, end = 0;
    if (std::sscanf(line.c_str(), "%lx-%lx", &begin, &end) == 2) {
      if (inside) break;
      inside = a >= begin && a < end;
      if (inside) {
        const auto slash = line.find('/');
        m.name = slash == std::string::npos ? line : line.substr(slash);
      }
      continue;
    }
    if (!inside) continue;
    std::istringstream in(line);
    std::string key;
    long kb = 0;
    in >> key >> kb;
    if (key == "Size:") m.size_kb = kb;
    if (key == "Rss:") m.rss_kb = kb;
    if (key == "VmFlags:") m.locked = (line + " ").find(" lo ") != std::string::npos;
  }
  return m;
}

TEST(Realtime, TheLoopsCodeAndStackAreLockedWholeOtherMemoryAsItIsTouched) {
  // Own process (ctest runs each test alone): the lock lasts until it exits.
  constexpr std::size_t kBytes = std::size_t{8} << 20;
  // Allocated before the loop starts, never written (as a reserve()d buffer): made resident.
  void* earlier = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(earlier, MAP_FAILED);
  ASSERT_EQ(mapping_of(earlier).rss_kb, 0);
  LoopMemory m;
  const void* stack = nullptr;
  std::thread t([&] {
    m = lock_loop_memory();
    int here = 0;
    stack = &here;
    const Mapping s = mapping_of(stack);  // while the thread, and so its stack, exists
    EXPECT_GT(s.size_kb, 0);
    EXPECT_TRUE(s.locked) << "the loop's stack";
    EXPECT_EQ(s.rss_kb, s.size_kb) << "the loop's stack";
  });
  t.join();
  ASSERT_TRUE(m.locked) << m.error;
  EXPECT_GE(m.objects, 4);  // the program, libc, libm, libstdc++ (and the loader, libgcc_s)
  EXPECT_GT(m.stack_bytes, 0u);
  // Code the loop runs, never called by this test before: resident and locked, every page.
  using Libm = double (*)(double);
  for (const void* code : {reinterpret_cast<const void*>(static_cast<Libm>(&::cbrt)),
                           reinterpret_cast<const void*>(&::clock_nanosleep),
                           reinterpret_cast<const void*>(&std::terminate),
                           reinterpret_cast<const void*>(&mapping_of)}) {
    const Mapping c = mapping_of(code);
    EXPECT_GT(c.size_kb, 0) << c.name;
    EXPECT_TRUE(c.locked) << c.name;
    EXPECT_EQ(c.rss_kb, c.size_kb) << c.name;
  }
  const Mapping e = mapping_of(earlier);
  EXPECT_TRUE(e.locked);
  EXPECT_EQ(e.rss_kb, static_cast<long>(kBytes / 1024));
  EXPECT_GE(m.data_bytes, kBytes);
  munmap(earlier, kBytes);
  // New memory is not faulted in (an 8 MiB buffer costs nothing) but locked once touched.
  void* fresh = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(fresh, MAP_FAILED);
  EXPECT_EQ(mapping_of(fresh).rss_kb, 0);
  static_cast<volatile char*>(fresh)[0] = 1;
  const Mapping touched = mapping_of(fresh);
  EXPECT_EQ(touched.rss_kb, sysconf(_SC_PAGESIZE) / 1024);
  EXPECT_TRUE(touched.locked);
  munmap(fresh, kBytes);
}
#endif

TEST(Realtime, WakeupLatencyIsHeldOrSaysWhyNot) {
  const CpuWakeupLatency held(0);
  EXPECT_EQ(held.held(), held.error().empty()) << held.error();
  if (held.held()) {
    // While held, the kernel reports the request in the same device.
    const int fd = ::open("/dev/cpu_dma_latency", O_RDONLY | O_CLOEXEC);
    ASSERT_GE(fd, 0);
    std::int32_t value = -1;
    EXPECT_EQ(::read(fd, &value, sizeof(value)), static_cast<ssize_t>(sizeof(value)));
    ::close(fd);
    EXPECT_EQ(value, 0);
  }
}

TEST(Realtime, PinsTheThreadToTheCpuAskedFor) {
  const int last_cpu = static_cast<int>(std::thread::hardware_concurrency()) - 1;
  RealtimeReport r;
  int ran_on = -2;
  std::thread t([&] {
    r = configure_realtime_thread(0, false, last_cpu);
    ran_on = sched_getcpu();
  });
  t.join();
  ASSERT_TRUE(r.affinity_error.empty()) << r.affinity_error;
  EXPECT_EQ(r.cpu, last_cpu);
  EXPECT_EQ(ran_on, last_cpu);
  // A CPU that does not exist is a report, not a crash.
  std::thread bad([&] { r = configure_realtime_thread(0, false, 4096); });
  bad.join();
  EXPECT_EQ(r.cpu, -1);
  EXPECT_FALSE(r.affinity_error.empty());
}

}  // namespace
}  // namespace ankle::rt
