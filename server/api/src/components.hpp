// The API's components (Moonraker's model): each feature registers its own routes with the
// router, in any order (the router is order-free), and owns the state they share: the login
// back-off and password lane belong to auth, the WebSocket hub and its tickets to the
// WebSocket component, the GET /device body cache and the e-stop's once-per-minute audit to
// the device. What every component works on (device, store, options) is the Context
// (call.hpp); the Api owns the context, the components and the router.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "ankle/api/login.hpp"
#include "ankle/http/http_values.hpp"
#include "call.hpp"
#include "device_body.hpp"
#include "once_per_minute.hpp"
#include "router.hpp"
#include "tickets.hpp"

namespace ankle::daemon::routes {

class WsHub;

/// One feature of the API: its routes, and the state they share.
class Component {
 public:
  Component() = default;
  virtual ~Component() = default;
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;
  /// Registers the component's routes; called once, in whatever order the components come.
  virtual void add_routes(Router& router) = 0;
};

/// POST /auth/login and /auth/logout (auth_routes.cpp): the login back-off and the password
/// lane are its own; a logout is passed on (the WebSocket component closes what it opened).
class AuthComponent final : public Component {
 public:
  using LoggedOut = std::function<void(const std::string& token)>;
  explicit AuthComponent(LoggedOut logged_out) : logged_out_(std::move(logged_out)) {}
  void add_routes(Router& router) override;

 private:
  HttpResponse login(Call& c);
  HttpResponse logout(Call& c);

  LoggedOut logged_out_;
  LoginDesk logins_;
};

/// POST /auth/ws-ticket, the upgrade of /api/v1/ws and the hub behind it (ws_routes.cpp).
class WsComponent final : public Component {
 public:
  explicit WsComponent(Context& context);
  ~WsComponent() override;
  void add_routes(Router& router) override;
  /// The upgrade of /api/v1/ws: origin and single-use ticket checked, then the hub's handler.
  std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accept(const HttpRequest& r);
  /// `token` was logged out: its tickets die with it, and so do the WebSockets opened with them.
  void logged_out(const std::string& token);
  /// Every token of `user_id` but `kept_token` ended (an admin disabled the account or reset
  /// its password): their tickets die, and their WebSockets are told `reason` and closed.
  void tokens_ended(std::int64_t user_id, const std::string& kept_token, const std::string& reason);

 private:
  HttpResponse ws_ticket(Call& c);

  Context& context_;
  std::shared_ptr<WsHub> hub_;
  Tickets tickets_;
};

/// GET/POST /users and PATCH /users/{name} (user_routes.cpp): an account's tokens that a change
/// ended (disabled, password reset) are passed on, so that its WebSockets close at once.
class UsersComponent final : public Component {
 public:
  /// `user_id`'s tokens but `kept_token` ended; `reason`: "account_disabled", "password_reset".
  using TokensEnded = std::function<void(std::int64_t user_id, const std::string& kept_token,
                                         const std::string& reason)>;
  explicit UsersComponent(TokensEnded ended) : ended_(std::move(ended)) {}
  void add_routes(Router& router) override;

 private:
  HttpResponse change_user(Call& c);

  TokensEnded ended_;
};

/// The device and the server (device_routes.cpp): health, the OpenAPI document, metrics, the
/// device's state and limits, the e-stop, keep-alives and the reset/home/disable commands.
class DeviceComponent final : public Component {
 public:
  explicit DeviceComponent(Context& context) : context_(context), body_(context.device) {}
  void add_routes(Router& router) override;
  /// GET /device on an I/O thread, never waiting (Api::answer_at_once); none when the request
  /// is another, its token not known from memory, or the cached body too old.
  std::optional<HttpResponse> answer_at_once(const HttpRequest& r) const;
  /// Joined into GET /metrics.
  void set_http_metrics(std::function<std::string()> f) { http_metrics_ = std::move(f); }

 private:
  HttpResponse estop(Call& c);
  HttpResponse device(Call& c);
  HttpResponse metrics(Call& c);

  Context& context_;
  DeviceBodyCache body_;
  OncePerMinute estop_refusals_;
  std::function<std::string()> http_metrics_;
};

/// A component whose routes share no state of their own (patients, plans, sessions,
/// assessments, audit): each file's routes, registered by its add function.
class RoutesOnly final : public Component {
 public:
  explicit RoutesOnly(void (*add)(Router& router)) : add_(add) {}
  void add_routes(Router& router) override { add_(router); }

 private:
  void (*add_)(Router& router);
};

}  // namespace ankle::daemon::routes
