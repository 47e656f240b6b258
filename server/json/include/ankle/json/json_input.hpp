// Untrusted JSON in (REST bodies, WebSocket messages): bounded before it is parsed, so that no
// request can exhaust the stack or the heap. Depth is checked by a linear scan of the bytes,
// without recursion, before nlohmann's parser builds anything.
#pragma once

#include <cstddef>
#include <string_view>

#include <nlohmann/json.hpp>

namespace ankle::json {

struct InputLimits {
  std::size_t max_bytes = 1 << 20;
  int max_depth = 32;  ///< nested arrays and objects; the API's documents need 4
};

enum class InputError { none, too_large, too_deep, malformed };

/// The deepest nesting of arrays and objects in `text` (strings and escapes skipped); stops
/// counting once past `stop_at`.
[[nodiscard]] int nesting_depth(std::string_view text, int stop_at) noexcept;

/// Parses `text` into `out` when it is within `limits`; never throws. `out` is discarded
/// unless the result is InputError::none.
[[nodiscard]] InputError parse_input(std::string_view text, nlohmann::json& out,
                                     const InputLimits& limits = {}) noexcept;

}  // namespace ankle::json
