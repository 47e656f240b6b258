#include "ankle/json/json_input.hpp"

namespace ankle::json {

int nesting_depth(std::string_view text, int stop_at) noexcept {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    switch (c) {
      case '"':
        in_string = true;
        break;
      case '[':
      case '{':
        if (++depth > deepest) deepest = depth;
        if (deepest > stop_at) return deepest;
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default:
        break;
    }
  }
  return deepest;
}

InputError parse_input(std::string_view text, nlohmann::json& out,
                       const InputLimits& limits) noexcept {
  out = nlohmann::json(nlohmann::json::value_t::discarded);
  if (text.size() > limits.max_bytes) return InputError::too_large;
  if (nesting_depth(text, limits.max_depth) > limits.max_depth) return InputError::too_deep;
  try {
    out = nlohmann::json::parse(text, nullptr, false);
  } catch (...) {  // bad_alloc: refuse the input, keep the daemon
    out = nlohmann::json(nlohmann::json::value_t::discarded);
  }
  return out.is_discarded() ? InputError::malformed : InputError::none;
}

}  // namespace ankle::json
