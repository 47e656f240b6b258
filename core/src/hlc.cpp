// The hybrid logical clock's two steps (Kulkarni et al., "Logical Physical Clocks", 2014).
#include "ankle/core/hlc.hpp"

#include <algorithm>

namespace ankle::core {

Hlc hlc_tick(const Hlc& last, std::int64_t now_ms, const std::string& instance) {
  if (now_ms > last.physical_ms) return {now_ms, 0, instance};
  return {last.physical_ms, last.counter + 1, instance};
}

Hlc hlc_receive(const Hlc& last, const Hlc& seen, std::int64_t now_ms,
                const std::string& instance) {
  const std::int64_t physical = std::max({last.physical_ms, seen.physical_ms, now_ms});
  std::int64_t counter = 0;
  if (physical == last.physical_ms && physical == seen.physical_ms)
    counter = std::max(last.counter, seen.counter) + 1;
  else if (physical == last.physical_ms)
    counter = last.counter + 1;
  else if (physical == seen.physical_ms)
    counter = seen.counter + 1;
  return {physical, counter, instance};
}

}  // namespace ankle::core
