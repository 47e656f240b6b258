// Real-time thread helpers for the control loop (docs/architecture.md): SCHED_FIFO and mlockall
// that report what they could not do instead of failing, a periodic timer on CLOCK_MONOTONIC with
// clock_nanosleep(TIMER_ABSTIME), and jitter statistics kept in a fixed histogram.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <string>

namespace ankle::rt {

struct RealtimeReport {
  bool sched_fifo = false;
  int priority = 0;
  std::string sched_error;  ///< why SCHED_FIFO was not set (empty when it was)
  bool memory_locked = false;
  std::string lock_error;
  int cpu = -1;  ///< the CPU the thread is pinned to (-1: not pinned)
  std::string affinity_error;
};

/// What lock_loop_memory() locked.
struct LoopMemory {
  bool locked = false;
  std::string error;            ///< the first thing that could not be locked, and why
  int objects = 0;              ///< the program and the runtime libraries locked whole
  std::size_t code_bytes = 0;   ///< their loaded segments
  std::size_t data_bytes = 0;   ///< the private writable mappings at the time of the call
  std::size_t stack_bytes = 0;  ///< the calling thread's whole stack
};

/// Locks what the control loop runs on, so that no path of it, however rarely taken, waits
/// on the disk or on a page fault: the loaded segments of the program and of the C/C++
/// runtimes (libc, libm, libstdc++, libgcc_s, the dynamic loader) and every private writable
/// mapping that exists (the heap with the loop's preallocated memory, the calling thread's
/// stack), all faulted in now, and every page any thread touches from now on (mlockall with
/// MCL_ONFAULT). Libraries only other threads use (Fast DDS, OpenSSL, SQLite) stay out of RAM
/// until they are read. Call from the loop's thread before its first cycle, after the loop's
/// memory is allocated and written. Never throws; set-up code only.
[[nodiscard]] LoopMemory lock_loop_memory() noexcept;

/// Pins the calling thread to one CPU. Empty on success, else why not. Set-up code only.
std::string pin_thread_to_cpu(int cpu);

/// The stack size of every thread created from now on without its own attributes (std::thread,
/// Asio, Fast DDS): small, since the loop's is locked whole (lock_loop_memory) and the others'
/// pages are locked as they are touched. Call first thing in main(). Returns an error text, empty
/// on success.
[[nodiscard]] std::string set_default_thread_stack(std::size_t bytes);
inline constexpr std::size_t kDefaultThreadStackBytes = std::size_t{512} * 1024;

/// Tries SCHED_FIFO at `priority` for the calling thread, when asked lock_loop_memory(), and
/// when cpu >= 0 pins the thread to that CPU (keep it off the CPUs that
/// serve the network). Never throws; not permitted is a report, not an error. Set-up code only.
RealtimeReport configure_realtime_thread(int priority, bool lock_memory, int cpu = -1);

/// Asks the kernel's PM QoS (/dev/cpu_dma_latency) to keep CPUs out of idle states slower to
/// leave than `max_us`, as cyclictest does: deep C-states add their exit latency to every
/// wake-up of the loop. Held while the object lives; error() says why not when it could not.
class CpuWakeupLatency {
 public:
  explicit CpuWakeupLatency(int max_us) noexcept;
  ~CpuWakeupLatency();
  CpuWakeupLatency(const CpuWakeupLatency&) = delete;
  CpuWakeupLatency& operator=(const CpuWakeupLatency&) = delete;
  [[nodiscard]] bool held() const noexcept { return fd_ >= 0; }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  int fd_ = -1;
  std::string error_;
};

/// A timespec as nanoseconds (CLOCK_MONOTONIC times fit in 64 bits for centuries).
[[nodiscard]] inline std::int64_t to_ns(const timespec& t) noexcept {
  return std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}

/// Wakes at t0 + k·period on CLOCK_MONOTONIC. wait() is noexcept and allocation-free.
class PeriodicTimer {
 public:
  explicit PeriodicTimer(std::int64_t period_ns) noexcept : period_ns_(period_ns) {}
  /// Sets t0 = now.
  void start() noexcept;
  struct Tick {
    std::int64_t lateness_ns = 0;  ///< how late this wake-up was
    bool overrun = false;          ///< a whole period or more was missed (the schedule skips ahead)
    std::int64_t deadline_ns = 0;  ///< the deadline this wake-up was for (CLOCK_MONOTONIC)
  };
  [[nodiscard]] Tick wait() noexcept;
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }

 private:
  std::int64_t period_ns_;
  timespec next_{};
};

/// Period jitter histogram: 1 µs bins up to 10 ms, plus worst value and overrun count.
/// One writer (the loop thread, add(): a few stores, no sorting, no walking of the bins);
/// any thread reads, so the percentiles are computed off the real-time thread. A reader racing
/// the writer sees a histogram at most one sample apart from count().
class JitterStats {
 public:
  void add(std::int64_t lateness_ns, bool overrun) noexcept;
  /// p in [0, 1]: the lateness below which that share of samples lies (µs, bin resolution).
  [[nodiscard]] double percentile_us(double p) const noexcept;
  [[nodiscard]] double worst_us() const noexcept {
    return static_cast<double>(worst_ns_.load(std::memory_order_relaxed)) / 1000.0;
  }
  [[nodiscard]] std::uint64_t overruns() const noexcept {
    return overruns_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t count() const noexcept {
    return count_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::size_t kBins = 10000;
  std::array<std::atomic<std::uint32_t>, kBins + 1> bins_{};  // last bin: ≥ 10 ms
  std::atomic<std::uint64_t> count_{0}, overruns_{0};
  std::atomic<std::int64_t> worst_ns_{0};
};

}  // namespace ankle::rt
