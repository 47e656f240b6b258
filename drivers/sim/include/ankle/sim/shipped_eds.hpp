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
/// ankle-sim-force.eds: a load-cell node measuring the three legs' forces apart from the
/// drives (CiA 404-like: 0x7130:01–03, i16, 0.1 N), simulated when a bus description has one.
[[nodiscard]] const canopen::Eds& force_eds();
/// The files' text as compiled in.
[[nodiscard]] std::string_view drive_eds_text() noexcept;
[[nodiscard]] std::string_view io_eds_text() noexcept;
[[nodiscard]] std::string_view force_eds_text() noexcept;

}  // namespace ankle::sim
