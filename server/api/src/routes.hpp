// What every REST route works with: the services behind the API, the call (request, path
// segments, user, audit record) and the helpers the resources share. Each resource's file
// registers its endpoints through one add_*_routes function (router.hpp).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "ankle/api/api_options.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/daemon/device_service.hpp"
#include "ankle/http/http_values.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/safety/supervisor.hpp"
#include "ankle/store/store.hpp"
#include "router.hpp"

namespace ankle::daemon::routes {

using ankle::json::ApiError;
using ankle::json::fail;
using nlohmann::json;
using store::Role;

class WsHub;

/// The login back-off (docs/security.md, "Accounts"): failed logins count per (user, address),
/// and per address with the logins refused while another password was checked; past each
/// allowance every further one doubles a wait (1 s, 2 s, ... at most 5 min). A pair that has
/// logged in from its address before is not held up by that address's count, so a stranger
/// behind a ward's NAT gateway cannot lock its tablets out.
class LoginGuard {
 public:
  using Clock = std::chrono::steady_clock;
  /// Failures (and refusals) from one address, whatever the user names, before it waits.
  static constexpr int kAddressAllowance = 30;

  /// 429 while the pair or (unless the pair logged in from there before) the address waits.
  void check(const std::string& user, const std::string& address, Clock::time_point now);
  void failed(const std::string& user, const std::string& address, Clock::time_point now,
              int pair_allowance);
  /// A login from `address` refused because another password was being checked.
  void refused(const std::string& address, Clock::time_point now);
  void succeeded(const std::string& user, const std::string& address, Clock::time_point now);

 private:
  struct Failures {
    int count = 0;
    Clock::time_point last, blocked_until;
  };
  static void count_failure(std::map<std::string, Failures>& table, const std::string& key,
                            Clock::time_point now, int allowance);
  std::mutex mutex_;
  std::map<std::string, Failures> pairs_;               ///< by user + '\n' + address
  std::map<std::string, Failures> addresses_;           ///< by address
  std::map<std::string, Clock::time_point> logged_in_;  ///< pairs, at their last success
};

/// Password checks (argon2id: tens of milliseconds of CPU and 64 MiB each) on a thread of
/// their own at a low CPU priority, one at a time. A login flood then costs that thread and
/// the one light worker waiting for it, never the other light workers, which serve the
/// WebSocket keep-alives and every other request (a flood of 24 threads once put the
/// controlling tablet's keep-alive past the dead-man).
class PasswordLane {
 public:
  PasswordLane();
  ~PasswordLane();
  PasswordLane(const PasswordLane&) = delete;
  PasswordLane& operator=(const PasswordLane&) = delete;

  /// Runs `job` on the lane's thread and returns once it is done (rethrowing what it threw);
  /// false at once, without running it, while another job runs.
  bool run(const std::function<void()>& job);

 private:
  void work();
  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void()>* job_ = nullptr;
  bool done_ = false, stopping_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

/// Single-use WebSocket tickets, each tied to the token it was issued for. Unused ones are
/// capped per token, per user and in all, so that one user cannot take every ticket (an
/// observer once asked for the 1 000 there were, and no tablet could open its WebSocket).
class Tickets {
 public:
  static constexpr std::size_t kPerToken = 4, kPerUser = 16, kInAll = 1000;
  /// A new ticket for `user`; 429 when too many are unused.
  std::string issue(const store::User& user, const std::string& token, double lifetime_s);
  /// The ticket's user and token, once; nullopt when unknown or expired.
  std::optional<std::pair<store::User, std::string>> take(const std::string& ticket);
  /// Every ticket of `token` (logged out).
  void revoke(const std::string& token);

 private:
  struct Ticket {
    store::User user;
    std::string token;
    std::chrono::steady_clock::time_point expires;
  };
  std::mutex mutex_;
  std::map<std::string, Ticket> tickets_;
};

/// Everything the routes work on, owned by the Api.
struct Services {
  Services(DeviceService& d, store::Store& s, ApiOptions o);
  ~Services();
  Services(const Services&) = delete;
  Services& operator=(const Services&) = delete;

  DeviceService& device;
  store::Store& store;
  ApiOptions options;
  std::shared_ptr<WsHub> hub;
  std::function<std::string()> http_metrics;
  LoginGuard logins;
  PasswordLane passwords;
  Tickets tickets;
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
  Services& api;
  AuditContext& audit;
  const Router::Pattern& pattern;
  std::optional<store::User> user;  ///< on token routes
  std::string token;                ///< on token routes

  /// 403 unless the user has `role` (an admin has every role).
  void need(Role role) const;
  /// The 405 of the pattern ("POST only").
  [[noreturn]] void wrong_method() const;
};

// --- Shared by the resources.
HttpResponse json_response(unsigned status, const json& body);
HttpResponse error_response(const ApiError& e);
/// A path or query id; 404 "no such `what`" unless it is a number.
std::int64_t id_of(const std::string& text, const char* what);
/// The token of an `Authorization: Bearer` header; empty without one.
std::string bearer_token(const HttpRequest& r);
/// Why the loop refused a command, for a 409.
std::string state_conflict_message(const CommandResult& r);

/// The plan of `spec`, refused (422) when it is invalid or longer than `max_session_s`: the
/// length bounds every later sampling, metric and recording.
core::Plan build_plan(const core::PlanSpec& spec, double max_session_s);
/// The plan against the limits narrowed by the planning margin: the run-time check has
/// none, so a plan right at a limit would trip it on the servo's overshoot.
std::vector<core::TimedViolation> plan_violations(const core::Plan& plan,
                                                  const core::Kinematics& kin,
                                                  const safety::SafetyLimits& limits,
                                                  double margin_deg);
/// The 422 of a plan that leaves the limits, with its violations.
HttpResponse out_of_limits(const std::vector<core::TimedViolation>& violations);
/// The id of the patient /patients/{id}/... names; 404 unless it exists.
std::int64_t existing_patient_id(Call& c);
/// Merges `changes` into stored patient `id` (was `before`), checks the result against the
/// device's limits and stores it (audited with the limits before and after); 409 while the
/// patient's session runs. Returns the stored patient.
json change_patient(Call& c, std::int64_t id, const json& before, const json& changes);

/// An assessment session's program, refused (422, the field named) when the device cannot
/// run it.
core::Assessment build_assessment(const core::AssessmentSpec& spec, const ApiOptions& options,
                                  const safety::SafetyLimits& device);
/// The limits an assessment runs under: the patient's, with the device's ROM (or the
/// therapist's range ends) on the assessed axis so the assessment can find the patient's own
/// range there, and the torque bound of the assessment.
safety::SafetyLimits assessment_limits(const core::Assessment& a,
                                       const safety::SafetyLimits& patient,
                                       const safety::SafetyLimits& device, double margin_deg);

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

/// Writes the audit entry of an answered request; a failure is logged, never thrown.
void write_audit(store::Store& store, const HttpRequest& r, const AuditContext& ctx,
                 const HttpResponse& res, const std::string& outcome) noexcept;

/// The files of web/ (GET and HEAD), confined to it.
HttpResponse serve_static(const std::string& web_dir, const HttpRequest& r);

/// The upgrade of /api/v1/ws: origin and single-use ticket checked, then the hub's handler.
std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accept_websocket(
    Services& api, const HttpRequest& r);

}  // namespace ankle::daemon::routes
