// How the non-real-time side reads the control loop's rings (docs/architecture.md, data
// path). The daemon's hub and `ankled run` both read through here, so that the store, the
// WebSocket, DDS and the run report see the same samples in the same order with the same
// times.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>

#include "ankle/control/loop_types.hpp"
#include "ankle/json/record_json.hpp"

namespace ankle::session {

/// Drains both rings of `rings` (a SessionEngine, or anything with pop_event/pop_telemetry):
/// the events first, then the samples. A cycle pushes its events before its sample, so a
/// fault reaches its consumers before the sample that ends the session. Returns the number of
/// samples read.
template <typename Rings, typename OnEvent, typename OnSample>
std::size_t drain_rings(Rings& rings, OnEvent&& on_event, OnSample&& on_sample) {
  control::LoopEvent e;
  while (rings.pop_event(e))
    on_event(e);
  control::TelemetrySample s;
  std::size_t samples = 0;
  while (rings.pop_telemetry(s)) {
    on_sample(s);
    ++samples;
  }
  return samples;
}

/// The wall clock now (s since the epoch): the pair to a drain's loop time.
[[nodiscard]] inline double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The wall-clock time of a loop time: `loop_t_s` was `loop_now_s - loop_t_s` ago. A sample
/// published late carries the time it was measured, not the time it was read.
[[nodiscard]] inline double unix_at(double loop_t_s, double loop_now_s,
                                    double unix_now_s) noexcept {
  return unix_now_s - (loop_now_s - loop_t_s);
}

/// A safety event as stored and notified: the event in the API's units, and the session the
/// loop had loaded when it happened (none: the loop's 0 is no session id).
[[nodiscard]] inline store::SafetyEventRecord safety_record(const safety::SafetyEvent& event,
                                                            std::uint64_t loop_session_id) {
  std::optional<std::int64_t> session;
  if (loop_session_id != 0) session = static_cast<std::int64_t>(loop_session_id);
  return json::safety_event_record(event, session);
}

}  // namespace ankle::session
