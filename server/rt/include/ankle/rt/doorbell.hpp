// A wake-up from the real-time side to a waiting non-real-time thread (Linux futex). The
// consumer of the loop's rings would otherwise poll them; polling fast enough for a prompt
// command acknowledgement costs CPU all day on an idle device. ring() never blocks and makes a
// system call only while someone waits; wait_for() returns at the next ring or at the timeout.
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <ctime>

namespace ankle::rt {

class Doorbell {
 public:
  /// Any thread, real-time safe: counts the ring and wakes the waiters, if any.
  void ring() noexcept {
    count_.fetch_add(1, std::memory_order_seq_cst);
    // seq_cst on both sides: either this load sees the waiter, or the waiter's load of
    // count_ sees this ring (and the futex re-checks the value atomically).
    if (waiters_.load(std::memory_order_seq_cst) != 0)
      syscall(SYS_futex, word(), FUTEX_WAKE_PRIVATE, kWakeAll, nullptr, nullptr, 0);
  }

  /// The number of rings so far: read it before looking for work, then wait_for() it.
  [[nodiscard]] std::uint32_t count() const noexcept {
    return count_.load(std::memory_order_acquire);
  }

  /// Non-real-time side: returns once count() != seen, or after `timeout` (or a spurious
  /// wake-up: callers re-check their work, as with a condition variable).
  void wait_for(std::uint32_t seen, std::chrono::nanoseconds timeout) noexcept {
    if (timeout <= std::chrono::nanoseconds::zero()) return;
    waiters_.fetch_add(1, std::memory_order_seq_cst);
    if (count_.load(std::memory_order_seq_cst) == seen) {
      const auto s = std::chrono::duration_cast<std::chrono::seconds>(timeout);
      const timespec ts{static_cast<time_t>(s.count()),
                        static_cast<long>((timeout - s).count())};  // relative (FUTEX_WAIT)
      syscall(SYS_futex, word(), FUTEX_WAIT_PRIVATE, seen, &ts, nullptr, 0);
    }
    waiters_.fetch_sub(1, std::memory_order_seq_cst);
  }

 private:
  static constexpr int kWakeAll = 0x7fffffff;
  // The futex is the 32-bit counter itself (std::atomic<uint32_t> is lock-free and has the
  // layout of its value on Linux).
  [[nodiscard]] std::uint32_t* word() noexcept { return reinterpret_cast<std::uint32_t*>(&count_); }
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free);
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));

  std::atomic<std::uint32_t> count_{0};
  std::atomic<std::uint32_t> waiters_{0};
};

}  // namespace ankle::rt
