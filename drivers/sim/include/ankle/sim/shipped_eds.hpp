// The shipped EDS files of the simulated nodes (drivers/sim/eds/, installed under
// /usr/share/ankled/eds): the one source of the drive's and the I/O node's object dictionaries.
// They are compiled into the simulator at build time and parsed once, on first use, so that
// every ankle-sim answers as the files say wherever it runs (docs/can.md, "EDS and DCF").
#pragma once

#include <string_view>

#include "ankle/canopen/eds.hpp"

namespace ankle::sim {

/// ankle-sim-drive.eds: a CiA 402 servo drive with its load cell (0x2100).
[[nodiscard]] const canopen::Eds& drive_eds();
/// ankle-sim-io.eds: the CiA 401 strap/stop I/O node.
[[nodiscard]] const canopen::Eds& io_eds();
/// The files' text as compiled in.
[[nodiscard]] std::string_view drive_eds_text() noexcept;
[[nodiscard]] std::string_view io_eds_text() noexcept;

}  // namespace ankle::sim
