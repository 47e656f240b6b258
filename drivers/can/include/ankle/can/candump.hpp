// Bus traces in the `candump -l` log format, e.g. `(1700000000.123456) can0 181#2700E8030000`,
// so can-utils' canplayer and log2asc read them. Formatting is for the trace writer thread,
// never for the control loop.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "ankle/can/frame.hpp"

namespace ankle::can {

struct CandumpRecord {
  double timestamp_s = 0.0;
  std::string interface;
  Frame frame;
};

/// One log line without the newline. Standard ids print as 3 hex digits, extended and error
/// frames as 8 (error frames with the CAN_ERR_FLAG bit, as candump does); RTR as `#R`.
[[nodiscard]] std::string format_candump(double timestamp_s, std::string_view interface,
                                         const Frame& frame);

/// Parses one log line; nullopt when it is not a classic-CAN candump record.
[[nodiscard]] std::optional<CandumpRecord> parse_candump(std::string_view line);

}  // namespace ankle::can
