// Whether a request's Origin may act on the device: the two things a page of another site
// could otherwise reach from a browser on the ward, the WebSocket and the e-stop.
#pragma once

#include <algorithm>

#include "ankle/api/api_options.hpp"
#include "ankle/http/http_values.hpp"

namespace ankle::daemon::routes {

/// True without an Origin (not a browser's request from a page: a hardware button, curl),
/// for the device's own origin (the one the browser addressed: `Host`, a LAN address or
/// name), and for `[server].allowed_origins`.
inline bool origin_allowed(const ApiOptions& options, const HttpRequest& r) {
  if (r.origin.empty()) return true;
  if (r.origin == "http://" + r.host || r.origin == "https://" + r.host) return true;
  return std::find(options.allowed_origins.begin(), options.allowed_origins.end(), r.origin) !=
         options.allowed_origins.end();
}

}  // namespace ankle::daemon::routes
