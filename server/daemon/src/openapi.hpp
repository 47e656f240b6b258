// docs/openapi.json, embedded at build time (served at /api/v1/openapi.json).
#pragma once

namespace ankle::daemon {
extern const char* const kOpenApiJson;
}
