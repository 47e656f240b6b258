// The configuration file's bus description (private to server/config): the `[[bus.node]]`
// tables (docs/can.md, "Bringing up a drive from its EDS") to canopen::BusDescription, every
// error naming SOURCE:LINE:COL and the key, and the description's default as TOML text.
#pragma once

#include <string>

#include "ankle/canopen/bus_description.hpp"
#include "toml_reader.hpp"

namespace ankle::config {

/// The `[[bus.node]]` tables: none gives BusDescription::simulated(); otherwise each of leg1,
/// leg2, leg3 and strap_io once, a force node at most once, and the whole description
/// validated (canopen::validate) before it is returned: never half-applied.
[[nodiscard]] canopen::BusDescription read_bus(const Reader& r);

/// The simulated device's description as `[[bus.node]]` tables, commented.
[[nodiscard]] std::string default_bus_toml();

}  // namespace ankle::config
