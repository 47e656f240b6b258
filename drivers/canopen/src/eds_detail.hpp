// Private to the EDS reader and writer (eds.cpp, eds_values.cpp): a value's bytes or why not,
// so that each caller names the place (the key's line in a file, or the entry).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/canopen/eds.hpp"

namespace ankle::canopen::detail {

/// A CiA 306 integer (§4.6.3): decimal, 0x hexadecimal or 0-led octal, optionally negative,
/// surrounding blanks ignored; nullopt for anything else or beyond 63 bits.
[[nodiscard]] std::optional<std::int64_t> integer(std::string_view text);

/// The bytes `text` stands for in `entry`'s type on node `node_id`; nullopt and `why` when it
/// is not a value of that type or lies outside the entry's limits.
[[nodiscard]] std::optional<std::vector<std::uint8_t>> parse_value(const EdsEntry& entry,
                                                                   std::string_view text,
                                                                   std::uint8_t node_id,
                                                                   std::string& why);

}  // namespace ankle::canopen::detail
