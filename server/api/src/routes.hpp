// The REST resources: each resource's file registers its endpoints through one
// add_*_routes function (router.hpp), working on the call and services of call.hpp and the
// rules of domain_rules.hpp; the static files and the WebSocket upgrade beside them.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "ankle/http/http_values.hpp"
#include "call.hpp"
#include "domain_rules.hpp"
#include "router.hpp"

namespace ankle::daemon::routes {

// --- Each resource registers its endpoints (auth_routes.cpp, device_routes.cpp, ...).
void add_auth_routes(Router& router);
void add_device_routes(Router& router);
void add_patient_routes(Router& router);
void add_plan_routes(Router& router);
void add_session_routes(Router& router);
void add_assessment_routes(Router& router);
void add_user_routes(Router& router);
void add_audit_routes(Router& router);
void add_ws_routes(Router& router);

/// The files of web/ (GET and HEAD), confined to it.
HttpResponse serve_static(const std::string& web_dir, const HttpRequest& r);

/// The upgrade of /api/v1/ws: origin and single-use ticket checked, then the hub's handler.
std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accept_websocket(
    Services& api, const HttpRequest& r);

}  // namespace ankle::daemon::routes
