// What drives the session engine's cycles: the real-time loop on the monotonic clock
// (`ankled serve`, `ankled run`), or the caller's thread on simulated time (`ankled run --fast`,
// as fast as the CPU allows). Either way the simulated device is stepped right after each
// cycle and the candump trace stamps frames with the loop's clock, so both commands drive the
// device the same way. The loop runs at the device stack's rate (its engine's cycle).
#pragma once

#include <functional>
#include <memory>

#include "ankle/control/control_loop.hpp"
#include "ankle/device/device_stack.hpp"
#include "ankle/rt/realtime.hpp"

namespace ankle::daemon {

class LoopDriver {
 public:
  enum class Clock { monotonic, simulated };

  /// Starts driving `device` (which must outlive the driver) at its rate. Simulated time needs
  /// the simulated device (logic_error).
  LoopDriver(DeviceStack& device, Clock clock, const control::LoopOptions& options = {});
  ~LoopDriver();
  LoopDriver(const LoopDriver&) = delete;
  LoopDriver& operator=(const LoopDriver&) = delete;

  [[nodiscard]] Clock clock() const noexcept { return clock_; }
  /// Loop time now (s), in the clock the engine's cycles use.
  [[nodiscard]] double now_s() const noexcept;
  /// Simulated clock: runs the cycles of `seconds` of loop time in this thread and calls
  /// `between()` every `period_s` of loop time. Monotonic clock: sleeps `period_s` at a time
  /// for `seconds` while the loop runs, calling `between()` after each sleep. Both call it once
  /// more at the end.
  void advance(double seconds, double period_s, const std::function<void()>& between);
  /// What the real-time set-up achieved (monotonic clock; empty for simulated time).
  [[nodiscard]] const rt::RealtimeReport& realtime() const noexcept { return realtime_; }
  /// The loop's counters (simulated time: the rate and the cycles run, no jitter).
  [[nodiscard]] control::LoopStats stats() const;
  /// Stops the real-time loop (idempotent; the destructor calls it).
  void stop() noexcept;

 private:
  DeviceStack& device_;
  Clock clock_;
  double t_s_ = 0.0;  ///< simulated time
  std::unique_ptr<control::ControlLoop> loop_;
  rt::RealtimeReport realtime_;
};

}  // namespace ankle::daemon
