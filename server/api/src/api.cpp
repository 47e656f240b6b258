// The API's dispatcher (api.hpp): the components (components.hpp), each registering its own
// routes into the route table, tokens and roles, errors to their JSON body, the audit entry of
// each answered request.
#include "ankle/api/api.hpp"

#include <algorithm>
#include <array>
#include <cctype>

#include "ankle/device/log.hpp"
#include "ankle/service/boot_refusal.hpp"
#include "components.hpp"
#include "routes.hpp"

namespace ankle::daemon {
namespace routes {
/// What the Api owns: the context the components share, the components, and the route table
/// they registered into (each its own routes; the order is of no account: the most specific
/// pattern wins, a 405 names every method of its pattern).
struct Parts {
  Parts(DeviceService& device_service, store::Store& store, ApiOptions options)
      : context{device_service, store, std::move(options)},
        ws(context),
        auth([this](const std::string& token) { ws.logged_out(token); }),
        users([this](std::int64_t user_id, const std::string& kept, const std::string& reason) {
          ws.tokens_ended(user_id, kept, reason);
        }),
        device(context) {
    const std::array<Component*, 4> own{&ws, &auth, &users, &device};
    for (Component* c : own)
      c->add_routes(router);
    for (RoutesOnly& c : resources)
      c.add_routes(router);
  }

  Context context;
  WsComponent ws;
  AuthComponent auth;
  UsersComponent users;
  DeviceComponent device;
  std::array<RoutesOnly, 9> resources{
      RoutesOnly(add_patient_routes),       RoutesOnly(add_plan_routes),
      RoutesOnly(add_assessment_routes),    RoutesOnly(add_session_routes),
      RoutesOnly(add_audit_routes),         RoutesOnly(add_fhir_routes),
      RoutesOnly(add_goal_routes),          RoutesOnly(add_library_routes),
      RoutesOnly(add_clinic_history_routes)};
  Router router;  ///< last: destroyed first, before the components its handlers call
};

void Call::need(Role role) const {
  const bool ok = role == Role::observer || user->role == Role::admin ||
                  (role == Role::therapist && user->role == Role::therapist);
  if (!ok)
    fail(403, "forbidden",
         std::string("needs the ") + std::string(store::to_string(role)) + " role");
}

void Call::wrong_method() const {
  fail(405, "method_not_allowed", pattern.allowed + " only");
}

HttpResponse json_response(unsigned status, const json& body) {
  return {status, "application/json", body.dump(), {}};
}

HttpResponse error_response(const ApiError& e) {
  return json_response(e.status, ankle::json::error_body(e));
}

std::int64_t id_of(const std::string& text, const char* what) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), ::isdigit))
    fail(404, "not_found", std::string("no such ") + what);
  return std::stoll(text);
}

std::string bearer_token(const HttpRequest& r) {
  const std::string prefix = "Bearer ";
  return r.authorization.rfind(prefix, 0) == 0 ? r.authorization.substr(prefix.size())
                                               : std::string();
}

std::string state_conflict_message(const CommandResult& r) {
  if (r.timed_out) return "the control loop did not answer";
  switch (r.rejection) {
    case control::Rejection::latched:
      return "a safety fault is latched: reset it (POST /device/reset), then home";
    case control::Rejection::hazard_present:
      return "the hazard is still present: the fault cannot be reset yet";
    case control::Rejection::no_plan:
      return "no plan is loaded";
    case control::Rejection::strap_closed:
      return "a leg must be homed first, and homing needs the device empty: open the strap and "
             "take the foot out, then home";
    default:
      return std::string("not possible while the device is ") +
             std::string(control::to_string(r.state));
  }
}

void require_accepted(const DeviceService& device, const CommandResult& r) {
  if (r.accepted) return;
  if (const BootRefusal* refusal = device.refusal(); r.device_refused && refusal != nullptr)
    fail(503, "device_refused",
         "the device was refused at boot, nothing can move until it is fixed and ankled "
         "restarted: " +
             refusal->message);
  fail(409, "wrong_state", state_conflict_message(r));
}

}  // namespace routes

using routes::ApiError;
using routes::fail;

Api::Api(DeviceService& device, store::Store& store, ApiOptions options)
    : parts_(std::make_unique<routes::Parts>(device, store, std::move(options))) {}

Api::~Api() = default;

void Api::set_http_metrics(std::function<std::string()> f) {
  parts_->device.set_http_metrics(std::move(f));
}

Lane Api::lane(const HttpRequest& r) const {
  // The same dispatch as handle() and route(), so that no spelling of a heavy route runs light.
  if (!routes::is_api_path(r.path)) return Lane::light;
  const auto segments = routes::v1_segments(r.path);
  if (!segments) return Lane::light;
  const routes::Router::Match m = parts_->router.find(r.method, *segments);
  return m.route != nullptr ? m.route->lane : Lane::light;
}

std::optional<HttpResponse> Api::answer_at_once(const HttpRequest& r) {
  return parts_->device.answer_at_once(r);
}

bool Api::authenticated(const HttpRequest& r) {
  // On an I/O thread: the token cache only, and only when the store is free at once.
  return parts_->context.store.cached_user_for_token(routes::bearer_token(r)).has_value();
}

HttpResponse Api::handle(const HttpRequest& r) {
  const bool api = routes::is_api_path(r.path);
  routes::AuditContext ctx;
  HttpResponse res;
  std::string outcome;
  try {
    res = api ? route(r, ctx) : routes::serve_static(parts_->context.options.web_dir, r);
  } catch (const ApiError& e) {
    res = routes::error_response(e);
    outcome = e.code;
  } catch (const store::RecordTooLong& e) {
    res = routes::error_response({422, "too_long", e.what(), {}});
    outcome = "too_long";
  } catch (const store::StoreError& e) {
    res = routes::error_response({409, "conflict", e.what(), {}});
    outcome = "conflict";
  } catch (const std::bad_alloc&) {
    res = routes::error_response(
        {503, "out_of_memory", "the request needed more memory than is available", {}});
    outcome = "out_of_memory";
  } catch (const std::exception& e) {
    log::error("request_failed", {{"method", r.method}, {"path", r.path}, {"error", e.what()}});
    res = routes::error_response({500, "internal", "the request failed", {}});
    outcome = "internal";
  }
  if (api && r.method != "GET" && r.method != "HEAD" && !ctx.quiet) {
    store::Store& store = parts_->context.store;
    if (ctx.deferred) {
      // The e-stop's entry, written by a light worker once the answer is out (HttpResponse::
      // after); there the user may be looked up even when the token cache could not say.
      const HttpResponse status_only{res.status, {}, {}, {}};
      res.after = [&store, r, ctx, status_only, outcome]() mutable {
        if (ctx.username == "?")
          if (const auto user = store.user_for_token(routes::bearer_token(r)))
            ctx.username = user->name;
        routes::write_audit(store, r, ctx, status_only, outcome);
      };
    } else {
      routes::write_audit(store, r, ctx, res, outcome);
    }
  }
  return res;
}

HttpResponse Api::route(const HttpRequest& r, routes::AuditContext& ctx) {
  const auto segments = routes::v1_segments(r.path);
  if (!segments) fail(404, "not_found", "no such endpoint");
  const routes::Router::Match m = parts_->router.find(r.method, *segments);
  const routes::Router::Pattern* pattern = m.pattern;
  // Open routes (health, login, the e-stop) answer before the token is looked at; everything
  // else, an unknown path included, needs one.
  std::optional<store::User> user;
  std::string token;
  if (pattern == nullptr || pattern->access != routes::Access::open) {
    if (r.authorization.rfind("Bearer ", 0) != 0) fail(401, "unauthorized", "missing bearer token");
    token = routes::bearer_token(r);
    user = parts_->context.store.user_for_token(token);
    if (!user) fail(401, "unauthorized", "invalid or expired token");
    ctx.username = user->name;
  }
  if (pattern == nullptr) fail(404, "not_found", "no such endpoint");
  routes::Call call{r,        *segments,       parts_->context, ctx,
                    *pattern, std::move(user), std::move(token)};
  if (m.route == nullptr) call.wrong_method();
  return m.route->handler(call);
}

std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> Api::accept_websocket(
    const HttpRequest& r) {
  return parts_->ws.accept(r);
}

}  // namespace ankle::daemon
