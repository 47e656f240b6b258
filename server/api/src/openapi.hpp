// docs/openapi.json, embedded at build time (served at /api/v1/openapi.json).
#pragma once

#include <string_view>

namespace ankle::daemon {
// The document's bytes, exactly as in docs/openapi.json of this build.
[[nodiscard]] std::string_view openapi_json() noexcept;
}  // namespace ankle::daemon
