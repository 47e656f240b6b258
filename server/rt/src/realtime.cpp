#include "ankle/rt/realtime.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>

namespace ankle::rt {
namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;

void add_ns(timespec& t, std::int64_t ns) noexcept {
  t.tv_nsec += ns;
  while (t.tv_nsec >= kNsPerS) {
    t.tv_nsec -= kNsPerS;
    ++t.tv_sec;
  }
}
std::int64_t diff_ns(const timespec& a, const timespec& b) noexcept {
  return (a.tv_sec - b.tv_sec) * kNsPerS + (a.tv_nsec - b.tv_nsec);
}
}  // namespace

std::string pin_thread_to_cpu(int cpu) {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return "no such CPU: " + std::to_string(cpu);
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (rc != 0) return "CPU " + std::to_string(cpu) + " not set: " + std::strerror(rc);
  return {};
}

std::string set_default_thread_stack(std::size_t bytes) {
  pthread_attr_t attr;
  if (const int rc = pthread_attr_init(&attr); rc != 0)
    return std::string("thread attributes: ") + std::strerror(rc);
  int rc = pthread_attr_setstacksize(&attr, bytes);
  if (rc == 0) rc = pthread_setattr_default_np(&attr);
  pthread_attr_destroy(&attr);
  if (rc != 0) return std::string("default thread stack not set: ") + std::strerror(rc);
  return {};
}

RealtimeReport configure_realtime_thread(int priority, bool lock_memory, int cpu) {
  RealtimeReport r;
  if (cpu >= 0) {
    r.affinity_error = pin_thread_to_cpu(cpu);
    if (r.affinity_error.empty()) r.cpu = cpu;
  }
  r.priority =
      std::clamp(priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
  sched_param param{};
  param.sched_priority = r.priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  r.sched_fifo = rc == 0;
  if (rc != 0) r.sched_error = std::string("SCHED_FIFO not set: ") + std::strerror(rc);
  if (lock_memory) {
    r.memory_locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    if (!r.memory_locked) r.lock_error = std::string("mlockall failed: ") + std::strerror(errno);
  }
  return r;
}

CpuWakeupLatency::CpuWakeupLatency(int max_us) noexcept {
  fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) {
    error_ = std::string("/dev/cpu_dma_latency: ") + std::strerror(errno);
    return;
  }
  const std::int32_t value = std::max(0, max_us);
  if (::write(fd_, &value, sizeof(value)) != static_cast<ssize_t>(sizeof(value))) {
    error_ = std::string("/dev/cpu_dma_latency: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
  }
}

CpuWakeupLatency::~CpuWakeupLatency() {
  if (fd_ >= 0) ::close(fd_);  // the kernel drops the request with the descriptor
}

void PeriodicTimer::start() noexcept {
  clock_gettime(CLOCK_MONOTONIC, &next_);
}

PeriodicTimer::Tick PeriodicTimer::wait() noexcept {
  add_ns(next_, period_ns_);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_, nullptr) == EINTR) {
  }
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  Tick tick;
  tick.lateness_ns = std::max<std::int64_t>(0, diff_ns(now, next_));
  if (tick.lateness_ns >= period_ns_) {
    // Missed whole periods: skip them rather than firing a burst of catch-up cycles.
    tick.overrun = true;
    const std::int64_t missed = tick.lateness_ns / period_ns_;
    add_ns(next_, missed * period_ns_);
  }
  return tick;
}

void JitterStats::add(std::int64_t lateness_ns, bool overrun) noexcept {
  // Single writer: plain load + store, no read-modify-write needed.
  const auto bin = static_cast<std::size_t>(std::clamp<std::int64_t>(lateness_ns / 1000, 0, kBins));
  constexpr auto relaxed = std::memory_order_relaxed;
  bins_[bin].store(bins_[bin].load(relaxed) + 1, relaxed);
  if (overrun) overruns_.store(overruns_.load(relaxed) + 1, relaxed);
  if (lateness_ns > worst_ns_.load(relaxed)) worst_ns_.store(lateness_ns, relaxed);
  count_.store(count_.load(relaxed) + 1, std::memory_order_release);
}

double JitterStats::percentile_us(double p) const noexcept {
  const std::uint64_t count = count_.load(std::memory_order_acquire);
  if (count == 0) return 0.0;
  const auto rank =
      static_cast<std::uint64_t>(std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(count)));
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b <= kBins; ++b) {
    seen += bins_[b].load(std::memory_order_relaxed);
    if (seen >= std::max<std::uint64_t>(rank, 1))
      return static_cast<double>(b + 1);  // upper edge of the bin
  }
  return static_cast<double>(kBins);
}

}  // namespace ankle::rt
