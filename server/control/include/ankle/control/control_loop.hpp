// The real-time driver of SessionEngine (docs/architecture.md): a dedicated thread woken on
// CLOCK_MONOTONIC with clock_nanosleep(TIMER_ABSTIME) at the engine's cycle, optionally
// SCHED_FIFO and mlockall (reported, not fatal, when not permitted), with wake-up jitter,
// worst cycle time and overrun statistics published to other threads once a second.
#pragma once

#include <atomic>
#include <cstdint>
#include <ctime>
#include <functional>
#include <memory>
#include <thread>

#include "ankle/control/session_engine.hpp"
#include "ankle/rt/realtime.hpp"

namespace ankle::control {

/// How the loop's thread runs; its period is the engine's (SessionEngine::cycle_s).
struct LoopOptions {
  bool try_sched_fifo = true;
  int priority = 80;
  bool lock_memory = false;  ///< mlockall: the daemon turns it on; sanitizer builds cannot
  int cpu = -1;              ///< pin the loop thread to this CPU (-1: let the kernel choose)
};

struct LoopStats {
  double rate_hz = 0.0;
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  double jitter_p50_us = 0.0, jitter_p99_us = 0.0, jitter_p999_us = 0.0, jitter_max_us = 0.0;
  double cycle_max_us = 0.0;  ///< the longest time one cycle took to compute
  /// The time a cycle took to compute (the engine's cycle, not the after-cycle hook): its median
  /// and 99th percentile, 1 µs bins (what a mode's control law costs in the loop, bench/README.md).
  double cycle_p50_us = 0.0, cycle_p99_us = 0.0;
};

class ControlLoop {
 public:
  /// Runs `engine` at its cycle. Throws std::invalid_argument when that is not a positive
  /// period (the rate's range is the device stack's, loop_rate.hpp).
  ControlLoop(SessionEngine& engine, const LoopOptions& options);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Runs in the loop thread after every cycle, with that cycle's loop time: the simulated
  /// device answers there (it stands in for hardware that answers in parallel), and tests
  /// count allocations there.
  using AfterCycle = std::function<void(double t_s)>;
  /// Starts the thread and returns what real-time set-up it got.
  rt::RealtimeReport start(AfterCycle after_cycle = {});
  void stop() noexcept;
  [[nodiscard]] bool running() const noexcept { return running_.load(); }

  /// Loop time now (s since start), in the clock the engine's cycles use: for keep-alives.
  [[nodiscard]] double now_s() const noexcept;
  /// Any thread, at any time (the percentiles are computed here, by the caller).
  [[nodiscard]] LoopStats stats() const noexcept;

 private:
  void run(const AfterCycle& after_cycle);

  SessionEngine& engine_;
  LoopOptions options_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  timespec epoch_{};
  // 40 kB each: allocated by the constructor, never in the loop thread. The second histogram
  // holds each cycle's own computing time instead of the wake-up's lateness.
  std::unique_ptr<rt::JitterStats> jitter_, cycle_;
  std::atomic<double> cycle_max_{0};
};

}  // namespace ankle::control
