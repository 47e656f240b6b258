// What a REST route works with: what every component shares (Context: the device, the store,
// the options; the state of one feature belongs to its component, components.hpp), one request
// on its way through a route (Call) with what the audit log records of it, and the answers
// every resource writes the same way.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ankle/api/api_options.hpp"
#include "ankle/api/login.hpp"
#include "ankle/http/http_values.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"
#include "router.hpp"

namespace ankle::daemon::routes {

using ankle::json::ApiError;
using ankle::json::fail;
using nlohmann::json;
using store::Role;

/// What the components share, owned by the Api: no feature's state (that is its component's).
struct Context {
  DeviceService& device;
  store::Store& store;
  ApiOptions options;
};

/// What the audit log records of a request, filled in by the route.
struct AuditContext {
  std::string username;  ///< the authenticated user, or the name a login tried
  /// `username` is only what a login tried (it failed, or has not succeeded yet): the entry
  /// is aggregated like one without a user (write_audit).
  bool unverified_name = false;
  std::string detail;
  bool quiet = false;  ///< not audited (keep-alives)
  /// Audited after the answer, on a worker (the e-stop: it may not wait for the store).
  bool deferred = false;
};

/// One request on its way through a route.
struct Call {
  const HttpRequest& request;
  const std::vector<std::string>& path;  ///< the segments after /api/v1
  Context& api;
  AuditContext& audit;
  const Router::Pattern& pattern;
  std::optional<store::User> user;  ///< on token routes
  std::string token;                ///< on token routes

  /// 403 unless the user has `role` (an admin has every role).
  void need(Role role) const;
  /// The 405 of the pattern ("POST only").
  [[noreturn]] void wrong_method() const;
};

HttpResponse json_response(unsigned status, const json& body);
/// A path or query id; 404 "no such `what`" unless it is a number.
std::int64_t id_of(const std::string& text, const char* what);

/// Writes the audit entry of an answered request; a failure is logged, never thrown.
void write_audit(store::Store& store, const HttpRequest& r, const AuditContext& ctx,
                 const HttpResponse& res, const std::string& outcome) noexcept;

}  // namespace ankle::daemon::routes
