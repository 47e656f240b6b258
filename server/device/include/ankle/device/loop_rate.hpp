// The control loop's rate (docs/architecture.md): its default and the range it may be set in,
// written here only. The device stack runs everything cyclic at DeviceOptions::rate_hz: the
// master's SYNC, the session engine's cycle (and with it the supervisor's windows) and the
// real-time loop's period all derive from it. The config file ([device] rate_hz),
// `ankled run --rate-hz` and the loop benchmark only fill that field.
#pragma once

#include <string>

namespace ankle::daemon {

inline constexpr double kDefaultLoopRateHz = 500.0;
inline constexpr double kMinLoopRateHz = 100.0;
inline constexpr double kMaxLoopRateHz = 1000.0;

[[nodiscard]] inline bool loop_rate_allowed(double rate_hz) noexcept {
  return rate_hz >= kMinLoopRateHz && rate_hz <= kMaxLoopRateHz;  // NaN fails
}

/// "100..1000", for messages and help texts.
[[nodiscard]] inline std::string loop_rate_range() {
  return std::to_string(static_cast<int>(kMinLoopRateHz)) + ".." +
         std::to_string(static_cast<int>(kMaxLoopRateHz));
}

}  // namespace ankle::daemon
