// REST /api/v1 and the WebSocket JSON-RPC endpoint (docs/api.md): routing, roles,
// validation with the field named, login rate limits, single-use WebSocket tickets, static
// files from web/. Works on plain HttpRequest/HttpResponse values; Beast stays in
// http_server.cpp.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "ankle/daemon/device_service.hpp"
#include "ankle/daemon/http_server.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {

struct ApiOptions {
  std::string web_dir;
  double token_lifetime_s = 12 * 3600.0;
  double ticket_lifetime_s = 30.0;
  std::vector<std::string> allowed_origins;  ///< besides the page's own origin
  int login_failures_per_minute = 5;         ///< per (user, address), then back-off doubles
  double plan_margin_deg = 0.5;              ///< plans stay this far inside every ROM limit
  double max_session_s = 2 * 3600.0;         ///< longest plan a session or a preview may have
};

class Api {
 public:
  Api(DeviceService& device, store::Store& store, ApiOptions options);
  ~Api();
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;

  HttpResponse handle(const HttpRequest& request);
  /// Where the server runs a request (http_server.hpp): the e-stop on the I/O thread, plan
  /// builds and checks, previews, CSV exports and metrics on the heavy pool, the rest on the
  /// light pool. From the method and path alone; never blocks.
  [[nodiscard]] static Lane lane(const HttpRequest& request);
  /// Whether the request carries a valid token (it may then use a reserved connection slot).
  [[nodiscard]] bool authenticated(const HttpRequest& request);
  std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accept_websocket(
      const HttpRequest& request);
  /// Joined into GET /metrics.
  void set_http_metrics(std::function<std::string()> f) { http_metrics_ = std::move(f); }

 private:
  class WsHub;
  /// What the audit log records of a request, filled in by the route.
  struct AuditContext {
    std::string username;  ///< the authenticated user, or the name a login tried
    std::string detail;
    bool quiet = false;  ///< not audited (keep-alives)
    /// Audited after the answer, on a worker (the e-stop: it may not wait for the store).
    bool deferred = false;
  };
  HttpResponse route(const HttpRequest& r, AuditContext& ctx);
  void audit(const HttpRequest& r, const AuditContext& ctx, const HttpResponse& res,
             const std::string& outcome) noexcept;
  HttpResponse serve_static(const HttpRequest& r);
  /// Who sent an e-stop, for the log, without waiting: "-" without a token, "?" when the token
  /// is not known from memory (invalid, expired, or the store busy).
  std::string estop_user(const HttpRequest& r);

  DeviceService& device_;
  store::Store& store_;
  ApiOptions options_;
  std::shared_ptr<WsHub> hub_;
  std::function<std::string()> http_metrics_;

  std::mutex mutex_;
  struct Ticket {
    store::User user;
    std::string token;  ///< the token it was issued for: it dies with it
    std::chrono::steady_clock::time_point expires;
  };
  std::map<std::string, Ticket> tickets_;
  struct LoginFailures {
    int count = 0;
    std::chrono::steady_clock::time_point last, blocked_until;
  };
  std::map<std::string, LoginFailures> login_failures_;  ///< by user name and address
};

}  // namespace ankle::daemon
