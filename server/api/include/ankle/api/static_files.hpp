// The tablet UI's files (web/) served read-only, confined to their directory, with the
// tablet's security headers (Content-Security-Policy, X-Frame-Options): the robot's API serves
// them, and the records host's clinic view serves the same tree (docs/clinic.md).
#pragma once

#include <string>

#include "ankle/http/http_values.hpp"

namespace ankle::daemon::routes {

/// The files of `web_dir` (GET and HEAD; "/" is index.html), confined to it: anything else is
/// a json::ApiError (404 not_found, 405 method_not_allowed).
HttpResponse serve_static(const std::string& web_dir, const HttpRequest& r);

}  // namespace ankle::daemon::routes
