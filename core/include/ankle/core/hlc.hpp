// The clinic's hybrid logical clock (docs/clinic.md, "Patients across robots"): a patient's
// record changed on two robots while they were apart is merged by which change is later, and
// wall clocks of robots disagree. A stamp is the physical time in ms, a counter for changes in
// the same ms (or while the wall clock lags a stamp already seen), and the store instance that
// made it as the last tie-break, so that no two robots' stamps are ever equal.
#pragma once

#include <cstdint>
#include <string>
#include <tuple>

namespace ankle::core {

struct Hlc {
  std::int64_t physical_ms = 0;
  std::int64_t counter = 0;
  std::string instance;  ///< the store instance (UUID) that made the stamp
  bool operator==(const Hlc&) const = default;
};

/// Physical time first, then the counter, then the instance. (Written out: clang-tidy 14
/// misreads a defaulted operator<=>.)
[[nodiscard]] inline bool operator<(const Hlc& a, const Hlc& b) noexcept {
  return std::tie(a.physical_ms, a.counter, a.instance) <
         std::tie(b.physical_ms, b.counter, b.instance);
}
[[nodiscard]] inline bool operator>(const Hlc& a, const Hlc& b) noexcept {
  return b < a;
}
[[nodiscard]] inline bool operator<=(const Hlc& a, const Hlc& b) noexcept {
  return !(b < a);
}
[[nodiscard]] inline bool operator>=(const Hlc& a, const Hlc& b) noexcept {
  return !(a < b);
}

/// The stamp of a change made here: later than `last` (the clock's state) and than no wall
/// time before `now_ms`, whatever the wall clock did since.
[[nodiscard]] Hlc hlc_tick(const Hlc& last, std::int64_t now_ms, const std::string& instance);

/// The clock's state after a stamp `seen` arrived from another robot: later than both, so
/// that a change made here afterwards is later than the change it has seen.
[[nodiscard]] Hlc hlc_receive(const Hlc& last, const Hlc& seen, std::int64_t now_ms,
                              const std::string& instance);

}  // namespace ankle::core
