#include "ankle/daemon/api.hpp"

#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "ankle/control/telemetry_csv.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/motion_series.hpp"
#include "ankle/core/transfer.hpp"
#include "ankle/core/units.hpp"
#include "ankle/daemon/log.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/json/json_input.hpp"
#include "openapi.hpp"

namespace ankle::daemon {
namespace {

using nlohmann::json;
using store::Role;

constexpr const char* kVersion = ANKLE_VERSION;

/// An API error: status, code, message, and the field when one is to blame.
struct ApiError {
  unsigned status;
  std::string code, message, field;
};

HttpResponse json_response(unsigned status, const json& body) {
  return {status, "application/json", body.dump(), {}};
}

HttpResponse error(const ApiError& e) {
  json body = {{"error", {{"code", e.code}, {"message", e.message}}}};
  if (!e.field.empty()) body["error"]["field"] = e.field;
  return json_response(e.status, body);
}

[[noreturn]] void fail(unsigned status, std::string code, std::string message,
                       std::string field = {}) {
  throw ApiError{status, std::move(code), std::move(message), std::move(field)};
}

json parse_body(const HttpRequest& r) {
  if (r.body.empty()) fail(400, "bad_json", "the request needs a JSON body");
  json value;
  switch (ankle::json::parse_input(r.body, value)) {
    case ankle::json::InputError::none:
      break;
    case ankle::json::InputError::too_large:
      fail(413, "too_large", "the body is too large");
    case ankle::json::InputError::too_deep:
      fail(400, "too_deep", "the body nests arrays or objects too deeply");
    case ankle::json::InputError::malformed:
      fail(400, "bad_json", "the body is not valid JSON");
  }
  if (!value.is_object()) fail(400, "bad_json", "the body must be a JSON object");
  return value;
}

// --- Field validation: wrong type → 400 naming the field; out of range → 422.
double number(const json& j, const char* field, double lo, double hi, bool required,
              double fallback = 0.0, const std::string& prefix = {}) {
  const std::string name = prefix + field;
  if (!j.contains(field) || j[field].is_null()) {
    if (required) fail(422, "missing_field", name + " is required", name);
    return fallback;
  }
  const json& v = j[field];
  if (!v.is_number()) fail(400, "invalid_type", name + " must be a number", name);
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream m;
    m << name << " must lie in " << lo << ".." << hi;
    fail(422, "out_of_range", m.str(), name);
  }
  return x;
}

int integer(const json& j, const char* field, int lo, int hi, bool required, int fallback) {
  if (!j.contains(field) || j[field].is_null()) {
    if (required) fail(422, "missing_field", std::string(field) + " is required", field);
    return fallback;
  }
  const json& v = j[field];
  if (!v.is_number_integer() &&
      !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
    fail(400, "invalid_type", std::string(field) + " must be a whole number", field);
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi)
    fail(422, "out_of_range",
         std::string(field) + " must lie in " + std::to_string(lo) + ".." + std::to_string(hi),
         field);
  return static_cast<int>(x);
}

std::string text(const json& j, const char* field, std::size_t max_len, bool required) {
  if (!j.contains(field) || j[field].is_null()) {
    if (required) fail(422, "missing_field", std::string(field) + " is required", field);
    return {};
  }
  if (!j[field].is_string())
    fail(400, "invalid_type", std::string(field) + " must be a string", field);
  std::string s = j[field].get<std::string>();
  if (s.size() > max_len)
    fail(422, "out_of_range", std::string(field) + " is longer than " + std::to_string(max_len),
         field);
  return s;
}

core::PlanSpec plan_from_json(const json& p) {
  if (!p.is_object()) fail(400, "invalid_type", "plan must be an object", "plan");
  core::PlanSpec s;
  const std::string profile = text(p, "profile", 32, true);
  const auto kind = core::profile_from_string(profile);
  if (!kind)
    fail(422, "out_of_range", "profile must be trapezoid, blended, sine, scurve or minjerk",
         "profile");
  s.profile = *kind;
  const std::string motion =
      p.contains("motion") ? text(p, "motion", 64, false) : "plantarflexion_dorsiflexion";
  const auto m = core::motion_from_string(motion);
  if (!m)
    fail(422, "out_of_range",
         "motion must be plantarflexion_dorsiflexion, inversion_eversion or adduction_abduction",
         "motion");
  s.motion = *m;
  s.amplitude_rad = core::deg_to_rad(number(p, "amplitude_deg", 0.0, 90.0, true));
  if (p.contains("amplitude_neg_deg") && !p["amplitude_neg_deg"].is_null())
    s.amplitude_neg_rad = core::deg_to_rad(number(p, "amplitude_neg_deg", 0.0, 90.0, true));
  s.omega_max_rad_s = core::deg_to_rad(number(p, "omega_max_deg_s", 0.0, 1000.0, true));
  s.ramp_s = number(p, "ramp_s", 0.0, 600.0, true);
  s.cycles = integer(p, "cycles", 1, 1000, false, 1);
  s.hold_s = number(p, "hold_s", 0.0, 600.0, false, 0.0);
  s.warmup_cycles = integer(p, "warmup_cycles", 0, 1000, false, 0);
  if (p.contains("warmup_start_fraction"))
    s.warmup_start_fraction = number(p, "warmup_start_fraction", 0.0, 1.0, true);
  return s;
}

/// The plan of `spec`, refused (422) when it is invalid or longer than `max_session_s`: the
/// length bounds every later sampling, metric and recording.
core::Plan build_plan(const core::PlanSpec& spec, double max_session_s) {
  try {
    core::Plan plan(spec);
    if (plan.duration_s() > max_session_s) {
      std::ostringstream m;
      m << "the plan lasts " << std::lround(plan.duration_s()) << " s, longer than the "
        << std::lround(max_session_s) << " s a session may have";
      fail(422, "plan_too_long", m.str(), "cycles");
    }
    return plan;
  } catch (const core::PlanError& e) {
    fail(422, "invalid_plan", e.what(), e.field());
  }
}

/// The plan against the limits narrowed by the planning margin: the run-time check has
/// none, so a plan right at a limit would trip it on the servo's overshoot.
std::vector<core::TimedViolation> plan_violations(const core::Plan& plan,
                                                  const core::Kinematics& kin,
                                                  const safety::SafetyLimits& limits,
                                                  double margin_deg) {
  core::RomLimits rom = limits.rom;
  const double margin = core::deg_to_rad(margin_deg);
  for (const core::RomField& f : core::kRomFields)
    rom.*f.member = std::max(0.0, rom.*f.member - margin);
  return core::check_plan(plan, kin, rom,
                          {limits.angular_speed_rad_s, limits.angular_accel_rad_s2});
}

HttpResponse out_of_limits(const std::vector<core::TimedViolation>& violations) {
  json e = {{"error",
             {{"code", "plan_out_of_limits"},
              {"message", "the plan leaves the patient's or the device's limits"},
              {"field", "plan"},
              {"violations", ankle::json::timed_violations(violations)}}}};
  return json_response(422, e);
}

/// Validates a patient document against the device limits (a patient may only narrow them)
/// and returns it normalised: every ROM limit and the force limit present.
json normalise_patient(const json& in, const safety::SafetyLimits& device) {
  json out;
  out["pseudonym"] = text(in, "pseudonym", 64, true);
  static const std::regex kPseudonym("[A-Za-z0-9_.-]{1,64}");
  if (!std::regex_match(out["pseudonym"].get<std::string>(), kPseudonym))
    fail(422, "out_of_range", "pseudonym must be 1-64 letters, digits, '_', '-' or '.'",
         "pseudonym");
  out["display_name"] = text(in, "display_name", 128, false);
  json rom = json::object();
  const json given = in.contains("rom_limits_deg") ? in["rom_limits_deg"] : json::object();
  if (!given.is_object())
    fail(400, "invalid_type", "rom_limits_deg must be an object", "rom_limits_deg");
  for (auto it = given.begin(); it != given.end(); ++it) {
    const bool known =
        std::any_of(core::kRomFields.begin(), core::kRomFields.end(),
                    [&](const core::RomField& f) { return it.key() == core::to_string(f.limit); });
    if (!known)
      fail(422, "unknown_field", "rom_limits_deg." + it.key() + " is not a ROM limit",
           "rom_limits_deg." + it.key());
  }
  for (const core::RomField& f : core::kRomFields) {
    const std::string name(core::to_string(f.limit));
    const double device_deg = core::rad_to_deg(device.rom.*f.member);
    rom[name] = number(given, name.c_str(), 0.0, device_deg, false, device_deg, "rom_limits_deg.");
  }
  out["rom_limits_deg"] = rom;
  out["force_limit_n"] = number(in, "force_limit_n", 1.0, device.force_n, false, device.force_n);
  return out;
}

safety::SafetyLimits patient_limits(const json& patient, const safety::SafetyLimits& device) {
  safety::SafetyLimits l = device;
  for (const core::RomField& f : core::kRomFields)
    l.rom.*f.member = core::deg_to_rad(patient["rom_limits_deg"].value(
        std::string(core::to_string(f.limit)), core::rad_to_deg(device.rom.*f.member)));
  l.force_n = patient.value("force_limit_n", device.force_n);
  return device.narrowed_by(l);
}

/// A session's clinical record: the therapist's notes, the patient's pain (0-10) before and
/// after.
struct SessionNotes {
  std::string notes;
  std::optional<int> pain_before, pain_after;
};

SessionNotes session_notes(const json& session) {
  SessionNotes n;
  n.notes = session.value("notes", std::string());
  if (session.contains("pain_before") && session["pain_before"].is_number_integer())
    n.pain_before = session["pain_before"].get<int>();
  if (session.contains("pain_after") && session["pain_after"].is_number_integer())
    n.pain_after = session["pain_after"].get<int>();
  return n;
}

/// Merges the fields `body` names (null clears a rating) into `n`; 400/422 as elsewhere.
void merge_session_notes(const json& body, SessionNotes& n) {
  if (body.contains("notes")) n.notes = text(body, "notes", 4000, false);
  for (const auto& [field, target] :
       {std::pair{"pain_before", &n.pain_before}, std::pair{"pain_after", &n.pain_after}}) {
    if (!body.contains(field)) continue;
    if (body[field].is_null()) {
      target->reset();
    } else {
      *target = integer(body, field, 0, 10, true, 0);
    }
  }
}

json plan_json(const core::PlanSpec& s) {
  return ankle::json::plan_spec(s);
}

std::int64_t id_of(const std::string& text, const char* what) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), ::isdigit))
    fail(404, "not_found", std::string("no such ") + what);
  return std::stoll(text);
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : path) {
    if (c == '/') {
      if (!cur.empty()) parts.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) parts.push_back(cur);
  return parts;
}

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> raw(bytes);
  randombytes_buf(raw.data(), raw.size());
  std::string hex(bytes * 2 + 1, '\0');
  sodium_bin2hex(hex.data(), hex.size(), raw.data(), raw.size());
  hex.pop_back();
  return hex;
}

/// The token of an `Authorization: Bearer` header; empty without one.
std::string bearer_token(const HttpRequest& r) {
  const std::string prefix = "Bearer ";
  return r.authorization.rfind(prefix, 0) == 0 ? r.authorization.substr(prefix.size())
                                               : std::string();
}

std::string content_type_of(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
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
    default:
      return std::string("not possible while the device is ") +
             std::string(control::to_string(r.state));
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------
// WebSocket hub: JSON-RPC 2.0 over each connection.

class Api::WsHub : public WsHandler, public std::enable_shared_from_this<WsHub> {
 public:
  explicit WsHub(DeviceService& device) : device_(device) {}
  void attach() {
    std::weak_ptr<WsHub> weak = shared_from_this();
    listener_ = device_.subscribe([weak](const std::string& topic, const json& params) {
      if (auto self = weak.lock()) self->broadcast(topic, params);
    });
  }
  ~WsHub() override { device_.unsubscribe(listener_); }

  void on_open(const std::shared_ptr<WsConnection>& c) override { open(c, store::User{}); }
  void open(const std::shared_ptr<WsConnection>& c, const store::User& user) {
    const std::lock_guard lock(mutex_);
    Client client;
    client.user = user;
    clients_[c.get()] = {c, client};
  }

  void pause_active_session() {
    if (const auto active = device_.active_session())
      (void)device_.session_command(*active, control::CommandKind::pause);  // refused: not moving
  }

  void on_close(const std::shared_ptr<WsConnection>& c) override {
    const std::lock_guard lock(mutex_);
    // The controlling tablet vanishing is what the dead-man is for: the loop keeps expecting
    // keep-alives and pauses 2 s after the last one. Another tablet may take control.
    if (controller_ == c.get()) controller_ = nullptr;
    clients_.erase(c.get());
  }

  void on_message(const std::shared_ptr<WsConnection>& c, const std::string& text) override {
    json msg;
    const ankle::json::InputLimits limits{std::size_t{64} * 1024,
                                          ankle::json::InputLimits{}.max_depth};
    if (ankle::json::parse_input(text, msg, limits) != ankle::json::InputError::none ||
        !msg.is_object())
      return reply_error(c, nullptr, -32700, "parse error");
    const json id = msg.contains("id") ? msg["id"] : json(nullptr);
    if (msg.value("jsonrpc", "") != "2.0" || !msg.contains("method") || !msg["method"].is_string())
      return reply_error(c, id, -32600, "invalid request");
    const std::string method = msg["method"];
    const json params = msg.contains("params") ? msg["params"] : json::object();
    std::unique_lock lock(mutex_);
    auto it = clients_.find(c.get());
    if (it == clients_.end()) return;
    Client& client = it->second.second;
    if (method == "subscribe") {
      if (!params.is_object() || !params.contains("topics") || !params["topics"].is_array())
        return reply_error(c, id, -32602, "params.topics must be an array", lock);
      std::set<std::string> topics;
      for (const json& t : params["topics"]) {
        if (!t.is_string() || (t != "telemetry" && t != "session" && t != "safety"))
          return reply_error(c, id, -32602, "topics are telemetry, session and safety", lock);
        topics.insert(t.get<std::string>());
      }
      double rate = 10.0;
      if (params.contains("rate_hz")) {
        if (!params["rate_hz"].is_number() || !(params["rate_hz"].get<double>() >= 1.0) ||
            !(params["rate_hz"].get<double>() <= 100.0))
          return reply_error(c, id, -32602, "rate_hz must lie in 1..100", lock);
        rate = params["rate_hz"];
      }
      client.topics = topics;
      client.rate_hz = rate;
      lock.unlock();
      json result = {{"topics", topics}, {"rate_hz", rate}, {"snapshot", device_.device_json()}};
      return reply(c, id, result);
    }
    if (method == "keepalive") {
      const bool controlling = controller_ == c.get();
      if (controlling) controller_keepalive_s_ = device_.now_s();
      lock.unlock();
      if (controlling) device_.keepalive();
      return reply(c, id, {{"controlling", controlling}});
    }
    if (method == "take_control") {
      if (client.user.role == Role::observer)
        return reply_error(c, id, -32003, "observers cannot control the device", lock);
      // A controller silent for the dead-man time has lost control (its session paused):
      // another tablet may take over instead of waiting for it to disconnect.
      const bool quiet =
          device_.now_s() - controller_keepalive_s_ > device_.device_limits().deadman_s;
      if (controller_ != nullptr && controller_ != c.get() && !quiet)
        return reply_error(c, id, -32004, "another tablet controls the device", lock);
      std::shared_ptr<WsConnection> previous;
      if (controller_ != nullptr && controller_ != c.get()) {
        const auto old = clients_.find(controller_);
        if (old != clients_.end()) previous = old->second.first;
      }
      controller_ = c.get();
      controller_keepalive_s_ = device_.now_s();
      lock.unlock();
      device_.keepalive();
      if (previous)
        previous->send(json{{"jsonrpc", "2.0"},
                            {"method", "control_lost"},
                            {"params", {{"reason", "another tablet took control"}}}}
                           .dump(),
                       false);
      return reply(c, id, {{"controlling", true}});
    }
    if (method == "release_control") {
      const bool was = controller_ == c.get();
      if (was) controller_ = nullptr;
      lock.unlock();
      // Letting go while the robot moves is not a way to disarm the dead-man: it pauses.
      if (was) pause_active_session();
      return reply(c, id, {{"controlling", false}});
    }
    if (method == "ping") {
      lock.unlock();
      return reply(c, id, "pong");
    }
    return reply_error(c, id, -32601, "method not found", lock);
  }

 private:
  struct Client {
    store::User user;
    std::set<std::string> topics;
    double rate_hz = 10.0;
    double last_telemetry_t_s = -1e9;
    std::uint64_t seq = 0;
  };

  void broadcast(const std::string& topic, const json& params) {
    const std::lock_guard lock(mutex_);
    const bool telemetry = topic == "telemetry";
    const double t = telemetry ? params.value("t_s", 0.0) : 0.0;
    for (auto& [key, entry] : clients_) {
      Client& client = entry.second;
      if (client.topics.count(topic) == 0) continue;
      if (telemetry) {
        if (t - client.last_telemetry_t_s < 1.0 / client.rate_hz - 1e-4) continue;
        client.last_telemetry_t_s = t;
      }
      json p = params;
      p["seq"] = ++client.seq;
      entry.first->send(json{{"jsonrpc", "2.0"}, {"method", topic}, {"params", p}}.dump(),
                        telemetry);
    }
  }
  static void reply(const std::shared_ptr<WsConnection>& c, const json& id, const json& result) {
    c->send(json{{"jsonrpc", "2.0"}, {"id", id}, {"result", result}}.dump(), false);
  }
  static void reply_error(const std::shared_ptr<WsConnection>& c, const json& id, int code,
                          const char* message) {
    c->send(json{{"jsonrpc", "2.0"}, {"id", id}, {"error", {{"code", code}, {"message", message}}}}
                .dump(),
            false);
  }
  static void reply_error(const std::shared_ptr<WsConnection>& c, const json& id, int code,
                          const char* message, std::unique_lock<std::mutex>& lock) {
    lock.unlock();
    reply_error(c, id, code, message);
  }

  DeviceService& device_;
  int listener_ = 0;
  std::mutex mutex_;
  std::map<WsConnection*, std::pair<std::shared_ptr<WsConnection>, Client>> clients_;
  WsConnection* controller_ = nullptr;
  double controller_keepalive_s_ = -1e9;  ///< loop time of the controller's last keep-alive
};

// ---------------------------------------------------------------------------------------

Api::Api(DeviceService& device, store::Store& store, ApiOptions options)
    : device_(device),
      store_(store),
      options_(std::move(options)),
      hub_(std::make_shared<WsHub>(device)) {
  hub_->attach();
}

Api::~Api() = default;

Lane Api::lane(const HttpRequest& r) {
  // The same dispatch as handle() and route(), so that no spelling of a heavy route runs light.
  if (r.path.rfind("/api/", 0) != 0) return Lane::light;
  const std::vector<std::string> parts = split_path(r.path);
  if (parts.size() < 3 || parts[0] != "api" || parts[1] != "v1") return Lane::light;
  const std::vector<std::string> p(parts.begin() + 2, parts.end());
  const std::string& m = r.method;
  if (m == "POST" && p == std::vector<std::string>{"device", "estop"}) return Lane::io;
  const bool heavy =
      (m == "POST" && p == std::vector<std::string>{"plans", "preview"}) ||
      (m == "POST" && p == std::vector<std::string>{"sessions"}) ||
      (m == "POST" && p.size() == 3 && p[0] == "patients" && p[2] == "plans") ||
      (m == "GET" && p.size() == 3 && p[0] == "sessions" && p[2] == "telemetry.csv") ||
      (m == "GET" && p == std::vector<std::string>{"metrics"}) ||
      (m == "GET" && p == std::vector<std::string>{"audit.csv"});
  return heavy ? Lane::heavy : Lane::light;
}

bool Api::authenticated(const HttpRequest& r) {
  const std::string token = bearer_token(r);
  return !token.empty() && store_.user_for_token(token).has_value();
}

std::string Api::estop_user(const HttpRequest& r) {
  if (r.authorization.empty()) return "-";
  const auto user = store_.cached_user_for_token(bearer_token(r));
  return user ? user->name : "?";
}

HttpResponse Api::handle(const HttpRequest& r) {
  const bool api = r.path.rfind("/api/", 0) == 0 || r.path == "/api";
  AuditContext ctx;
  HttpResponse res;
  std::string outcome;
  try {
    res = api ? route(r, ctx) : serve_static(r);
  } catch (const ApiError& e) {
    res = error(e);
    outcome = e.code;
  } catch (const store::StoreError& e) {
    res = error({409, "conflict", e.what(), {}});
    outcome = "conflict";
  } catch (const std::bad_alloc&) {
    res = error({503, "out_of_memory", "the request needed more memory than is available", {}});
    outcome = "out_of_memory";
  } catch (const std::exception& e) {
    log::error("request_failed", {{"method", r.method}, {"path", r.path}, {"error", e.what()}});
    res = error({500, "internal", "the request failed", {}});
    outcome = "internal";
  }
  if (api && r.method != "GET" && r.method != "HEAD" && !ctx.quiet) {
    if (ctx.deferred) {
      // The e-stop's entry, written by a light worker once the answer is out (HttpResponse::
      // after); there the user may be looked up even when the token cache could not say.
      const HttpResponse status_only{res.status, {}, {}, {}};
      res.after = [this, r, ctx, status_only, outcome]() mutable {
        if (ctx.username == "?")
          if (const auto user = store_.user_for_token(bearer_token(r))) ctx.username = user->name;
        audit(r, ctx, status_only, outcome);
      };
    } else {
      audit(r, ctx, res, outcome);
    }
  }
  return res;
}

void Api::audit(const HttpRequest& r, const AuditContext& ctx, const HttpResponse& res,
                const std::string& outcome) noexcept {
  try {
    // The action is the route with its ids as {id}; the target is those ids.
    std::string action = r.method + " ", target;
    for (const std::string& part : split_path(r.path)) {
      const bool id =
          !part.empty() && part.size() <= 18 && std::all_of(part.begin(), part.end(), ::isdigit);
      action += "/" + (id ? std::string("{id}") : part.substr(0, 64));
      if (id) target += (target.empty() ? "" : ",") + part;
    }
    store::AuditEntry e;
    e.username = ctx.username;
    e.address = r.remote;
    e.action = action.substr(0, 200);
    e.target = target;
    e.outcome = std::to_string(res.status) + (outcome.empty() ? "" : " " + outcome);
    e.detail = ctx.detail.substr(0, 2000);
    store_.add_audit(e);
  } catch (const std::exception& e) {
    // The action has happened either way; a lost audit line is reported, not fatal.
    log::error("audit_write_failed", {{"path", r.path}, {"error", e.what()}});
  }
}

HttpResponse Api::serve_static(const HttpRequest& r) {
  if (r.method != "GET" && r.method != "HEAD")
    fail(405, "method_not_allowed", "static files are read-only");
  if (r.path.empty() || r.path[0] != '/') fail(404, "not_found", "no such file");
  std::string rel = r.path == "/" ? "index.html" : r.path.substr(1);
  // No way out of web/: no parent segments, no NUL, no backslash, no control character,
  // nothing absolute. Any file-system error (a name too long, say) is a missing file too.
  const std::filesystem::path p(rel);
  const bool odd = std::any_of(rel.begin(), rel.end(), [](char c) {
    return c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
  });
  if (odd || p.is_absolute()) fail(404, "not_found", "no such file");
  for (const auto& part : p)
    if (part == ".." || part == "." || part.native().size() > 255)
      fail(404, "not_found", "no such file");
  std::error_code ec;
  const std::filesystem::path root = std::filesystem::weakly_canonical(options_.web_dir, ec);
  if (ec) fail(404, "not_found", "no such file");
  const std::filesystem::path full = std::filesystem::weakly_canonical(root / p, ec);
  if (ec) fail(404, "not_found", "no such file");
  const std::string full_s = full.string(), root_s = root.string() + "/";
  if (full_s.rfind(root_s, 0) != 0 || !std::filesystem::is_regular_file(full, ec) || ec)
    fail(404, "not_found", "no such file");
  std::ifstream in(full, std::ios::binary);
  if (!in) fail(404, "not_found", "no such file");
  std::ostringstream body;
  body << in.rdbuf();
  HttpResponse res{200, content_type_of(full), body.str(), {}};
  res.headers.emplace_back("Content-Security-Policy",
                           "default-src 'self'; connect-src 'self' ws: wss:; img-src 'self' data:");
  return res;
}

HttpResponse Api::route(const HttpRequest& r, AuditContext& ctx) {
  const std::vector<std::string> parts = split_path(r.path);
  if (parts.size() < 2 || parts[0] != "api" || parts[1] != "v1")
    fail(404, "not_found", "no such endpoint");
  const std::vector<std::string> p(parts.begin() + 2, parts.end());
  const std::string& m = r.method;
  auto is = [&](std::initializer_list<const char*> want) {
    if (p.size() != want.size()) return false;
    std::size_t i = 0;
    for (const char* w : want) {
      if (std::string(w) != "*" && p[i] != w) return false;
      ++i;
    }
    return true;
  };

  // --- Without authentication.
  if (is({"health"})) {
    if (m != "GET") fail(405, "method_not_allowed", "GET only");
    return json_response(200, {{"status", "ok"}, {"version", kVersion}});
  }
  if (is({"openapi.json"})) {
    if (m != "GET") fail(405, "method_not_allowed", "GET only");
    return {200, "application/json", std::string(openapi_json()), {}};
  }
  if (is({"ws"})) fail(426, "upgrade_required", "/api/v1/ws takes WebSocket upgrades only");
  if (is({"auth", "login"})) {
    if (m != "POST") fail(405, "method_not_allowed", "POST only");
    const json body = parse_body(r);
    const std::string name = text(body, "username", 64, true);
    const std::string password = text(body, "password", 1024, true);
    ctx.username = name;
    const auto now = std::chrono::steady_clock::now();
    // Failures count per (user, address): a stranger guessing from elsewhere cannot lock a
    // ward's tablet out of its account. Past the allowance each further failure doubles the
    // wait (1 s, 2 s, ... up to 5 min), and a success clears the count.
    const std::string key = name + '\n' + r.remote;
    {
      const std::lock_guard lock(mutex_);
      const auto it = login_failures_.find(key);
      if (it != login_failures_.end() && now < it->second.blocked_until) {
        const auto wait_s =
            std::chrono::duration_cast<std::chrono::seconds>(it->second.blocked_until - now)
                .count() +
            1;
        fail(429, "too_many_attempts",
             "too many failed logins from this address: wait " + std::to_string(wait_s) + " s");
      }
    }
    const auto user = store_.check_password(name, password);
    if (!user) {
      {
        // The wait counts from the answer, not the request: checking a password takes time
        // (argon2, longer on a loaded machine), and the next guess comes after the answer.
        const auto failed_at = std::chrono::steady_clock::now();
        const std::lock_guard lock(mutex_);
        if (login_failures_.size() > 10000) login_failures_.clear();  // bounded memory
        LoginFailures& f = login_failures_[key];
        if (failed_at - f.last > std::chrono::minutes(15)) f.count = 0;
        f.last = failed_at;
        ++f.count;
        const int over = f.count - options_.login_failures_per_minute;
        if (over >= 0)
          f.blocked_until = failed_at + std::min<std::chrono::seconds>(
                                            std::chrono::seconds(1LL << std::min(over, 9)),
                                            std::chrono::minutes(5));
      }
      log::warn("login_failed", {{"user", name}, {"remote", r.remote}});
      fail(401, "bad_credentials", "wrong user name or password");
    }
    {
      const std::lock_guard lock(mutex_);
      login_failures_.erase(key);
    }
    const store::IssuedToken t = store_.issue_token(*user, options_.token_lifetime_s);
    return json_response(200, {{"token", t.token},
                               {"role", std::string(store::to_string(user->role))},
                               {"username", user->name},
                               {"expires_at", t.expires_at}});
  }

  // --- The emergency stop: no token needed (stopping is always safe; an expired tablet must
  // still stop), never queued (an atomic the loop reads at the start of its next cycle). It
  // runs on an I/O thread (Lane::io): nothing here may wait for a lock, so the user is named
  // only when the store answers at once (docs/security.md).
  if (is({"device", "estop"})) {
    if (m != "POST") fail(405, "method_not_allowed", "POST only");
    device_.estop();
    ctx.username = estop_user(r);
    ctx.deferred = true;
    log::warn("estop", {{"remote", r.remote}, {"user", ctx.username}});
    return json_response(200, {{"ok", true}});
  }

  // --- Everything else needs a token.
  const std::string prefix = "Bearer ";
  if (r.authorization.rfind(prefix, 0) != 0) fail(401, "unauthorized", "missing bearer token");
  const std::string token = r.authorization.substr(prefix.size());
  const auto user = store_.user_for_token(token);
  if (!user) fail(401, "unauthorized", "invalid or expired token");
  ctx.username = user->name;
  auto need = [&](Role role) {
    const bool ok = role == Role::observer || user->role == Role::admin ||
                    (role == Role::therapist && user->role == Role::therapist);
    if (!ok)
      fail(403, "forbidden",
           std::string("needs the ") + std::string(store::to_string(role)) + " role");
  };
  auto method = [&](const char* want) {
    if (m != want) fail(405, "method_not_allowed", std::string(want) + " only");
  };

  if (is({"auth", "logout"})) {
    method("POST");
    store_.revoke_token(token);
    // Its WebSocket tickets die with it.
    const std::lock_guard lock(mutex_);
    for (auto it = tickets_.begin(); it != tickets_.end();)
      it = it->second.token == token ? tickets_.erase(it) : std::next(it);
    return json_response(200, {{"ok", true}});
  }
  if (is({"auth", "ws-ticket"})) {
    method("POST");
    const std::string ticket = random_hex(24);
    const std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    for (auto it = tickets_.begin(); it != tickets_.end();)
      it = it->second.expires < now ? tickets_.erase(it) : std::next(it);
    if (tickets_.size() >= 1000) fail(429, "too_many_tickets", "too many unused tickets");
    tickets_[ticket] = {
        *user, token,
        now + std::chrono::milliseconds(static_cast<int>(options_.ticket_lifetime_s * 1000))};
    return json_response(200, {{"ticket", ticket}, {"expires_in_s", options_.ticket_lifetime_s}});
  }
  if (is({"device"})) {
    method("GET");
    return json_response(200, device_.device_json());
  }
  if (is({"device", "limits"})) {
    // What a plan may ask of this device: the UI states these ranges next to its fields.
    method("GET");
    const safety::SafetyLimits& l = device_.device_limits();
    // Degrees as configured (30, not 29.999999999999996 from the radians inside).
    auto deg = [](double rad) { return std::round(core::rad_to_deg(rad) * 1e6) / 1e6; };
    json rom = json::object();
    for (const core::RomField& f : core::kRomFields)
      rom[std::string(core::to_string(f.limit))] = deg(l.rom.*f.member);
    const core::TransferLimits homing;
    return json_response(200, {{"rom_limits_deg", rom},
                               {"force_limit_n", l.force_n},
                               {"angular_speed_deg_s", deg(l.angular_speed_rad_s)},
                               {"angular_accel_deg_s2", deg(l.angular_accel_rad_s2)},
                               {"deadman_s", l.deadman_s},
                               {"plan_margin_deg", options_.plan_margin_deg},
                               {"max_session_s", options_.max_session_s},
                               {"max_cycles", 1000},
                               {"homing_speed_deg_s", deg(homing.rate_rad_s)},
                               {"homing_accel_deg_s2", deg(homing.accel_rad_s2)}});
  }
  if (is({"device", "keepalive"})) {
    // For clients without a WebSocket (automation): feeds the dead-man like the tablet's
    // keep-alive. Not audited: it comes twice a second.
    method("POST");
    need(Role::therapist);
    ctx.quiet = true;
    device_.keepalive();
    return json_response(200, {{"ok", true}});
  }
  if (is({"audit"}) || is({"audit.csv"})) {
    method("GET");
    need(Role::admin);
    int limit = 200;
    std::int64_t before = 0;
    if (r.query.count("limit") != 0) {
      const std::string& l = r.query.at("limit");
      if (l.empty() || l.size() > 5 || !std::all_of(l.begin(), l.end(), ::isdigit) ||
          std::stoi(l) < 1 || std::stoi(l) > 10000)
        fail(422, "out_of_range", "limit must lie in 1..10000", "limit");
      limit = std::stoi(l);
    }
    if (r.query.count("before") != 0) before = id_of(r.query.at("before"), "audit entry");
    const auto entries = store_.audit(limit, before);
    if (p[0] == "audit.csv") {
      auto csv_field = [](const std::string& v) {
        std::string out = "\"";
        for (const char c : v)
          out += c == '"' ? std::string("\"\"") : std::string(1, c);
        // A leading =, +, - or @ would be a formula to a spreadsheet.
        if (!v.empty() && std::string("=+-@").find(v[0]) != std::string::npos) out.insert(1, "'");
        return out + "\"";
      };
      std::string csv = "id,at_unix_s,username,address,action,target,outcome,detail\n";
      for (const store::AuditEntry& e : entries) {
        std::ostringstream line;
        line.precision(3);
        line << std::fixed << e.id << ',' << e.at << ',' << csv_field(e.username) << ','
             << csv_field(e.address) << ',' << csv_field(e.action) << ',' << csv_field(e.target)
             << ',' << csv_field(e.outcome) << ',' << csv_field(e.detail) << '\n';
        csv += line.str();
      }
      HttpResponse res{200, "text/csv; charset=utf-8", csv, {}};
      res.headers.emplace_back("Content-Disposition", "attachment; filename=\"audit.csv\"");
      return res;
    }
    json out = json::array();
    for (const store::AuditEntry& e : entries)
      out.push_back({{"id", e.id},
                     {"at", e.at},
                     {"username", e.username},
                     {"address", e.address},
                     {"action", e.action},
                     {"target", e.target},
                     {"outcome", e.outcome},
                     {"detail", e.detail}});
    return json_response(200, out);
  }
  if (is({"device", "reset"}) || is({"device", "home"}) || is({"device", "disable"})) {
    method("POST");
    need(Role::therapist);
    const control::CommandKind kind = p[1] == "reset"  ? control::CommandKind::reset
                                      : p[1] == "home" ? control::CommandKind::home
                                                       : control::CommandKind::disable;
    const CommandResult res = device_.command(kind);
    if (!res.accepted) fail(409, "wrong_state", state_conflict_message(res));
    return json_response(200, device_.device_json());
  }
  if (is({"metrics"})) {
    method("GET");
    std::string text = device_.metrics_text();
    if (http_metrics_) text += http_metrics_();
    return {200, "text/plain; version=0.0.4", text, {}};
  }
  if (is({"users"})) {
    need(Role::admin);
    if (m == "POST") {
      const json body = parse_body(r);
      const std::string name = text(body, "username", 64, true);
      const auto role = store::role_from_string(text(body, "role", 16, true));
      if (!role) fail(422, "out_of_range", "role must be therapist, observer or admin", "role");
      const std::string password = text(body, "password", 1024, true);
      if (password.size() < 8)
        fail(422, "out_of_range", "password needs at least 8 characters", "password");
      if (!store::valid_user_name(name))
        fail(422, "out_of_range", "username must be 1-64 letters, digits, '_', '-', '.' or '@'",
             "username");
      ctx.detail = "user " + name + " as " + std::string(store::to_string(*role));
      const store::User u = store_.add_user(name, *role, password);
      return json_response(
          201,
          {{"id", u.id}, {"username", u.name}, {"role", std::string(store::to_string(u.role))}});
    }
    fail(405, "method_not_allowed", "POST only");
  }
  if (is({"patients"})) {
    if (m == "GET") return json_response(200, store_.patients());
    method("POST");
    need(Role::therapist);
    return json_response(
        201, store_.add_patient(normalise_patient(parse_body(r), device_.device_limits())));
  }
  if (is({"patients", "*"})) {
    const std::int64_t id = id_of(p[1], "patient");
    auto existing = store_.patient(id);
    if (!existing) fail(404, "not_found", "no such patient");
    if (m == "GET") return json_response(200, *existing);
    method("PATCH");
    need(Role::therapist);
    // The loop took the patient's limits when the session started: a change now would not
    // reach the supervisor, so it waits until the session has ended.
    if (const auto active = device_.active_session()) {
      const auto running = store_.session(*active);
      if (running && (*running)["patient_id"] == id)
        fail(409, "session_active",
             "the patient's session " + std::to_string(*active) +
                 " is running: stop it before changing the limits");
    }
    json merged = *existing;
    const json body = parse_body(r);
    for (auto it = body.begin(); it != body.end(); ++it) {
      if (it.key() == "rom_limits_deg" && it->is_object()) {
        for (auto jt = it->begin(); jt != it->end(); ++jt)
          merged["rom_limits_deg"][jt.key()] = *jt;
      } else if (it.key() != "id") {
        merged[it.key()] = *it;
      }
    }
    const json normalised = normalise_patient(merged, device_.device_limits());
    ctx.detail = json{{"before",
                       {{"rom_limits_deg", (*existing)["rom_limits_deg"]},
                        {"force_limit_n", (*existing)["force_limit_n"]}}},
                      {"after",
                       {{"rom_limits_deg", normalised["rom_limits_deg"]},
                        {"force_limit_n", normalised["force_limit_n"]}}}}
                     .dump();
    auto updated = store_.update_patient(id, normalised);
    if (!updated) fail(404, "not_found", "no such patient");
    return json_response(200, *updated);
  }
  if (is({"patients", "*", "plans"})) {
    const std::int64_t id = id_of(p[1], "patient");
    if (!store_.patient(id)) fail(404, "not_found", "no such patient");
    if (m == "GET") return json_response(200, store_.plans(id));
    method("POST");
    need(Role::therapist);
    const json body = parse_body(r);
    const core::PlanSpec spec = plan_from_json(body.contains("plan") ? body["plan"] : body);
    (void)build_plan(spec, options_.max_session_s);
    return json_response(201, store_.add_plan(id, plan_json(spec)));
  }
  if (is({"plans", "preview"})) {
    method("POST");
    const json body = parse_body(r);
    const core::PlanSpec spec = plan_from_json(body.contains("plan") ? body["plan"] : body);
    const core::Plan plan = build_plan(spec, options_.max_session_s);
    safety::SafetyLimits limits = device_.device_limits();
    if (body.contains("patient_id")) {
      if (!body["patient_id"].is_number_integer())
        fail(400, "invalid_type", "patient_id must be an integer", "patient_id");
      const auto patient = store_.patient(body["patient_id"].get<std::int64_t>());
      if (!patient) fail(404, "not_found", "no such patient");
      limits = patient_limits(*patient, limits);
    }
    const core::Kinematics& kin = device_.kinematics();
    const auto violations = plan_violations(plan, kin, limits, options_.plan_margin_deg);
    const core::Metrics metrics = core::compute_metrics(core::sample_plan(plan, 500.0), plan, kin);
    const double rate = std::clamp(2000.0 / std::max(plan.duration_s(), 1e-3), 1.0, 100.0);
    json warnings = json::array();
    for (const auto& w : plan.warnings())
      warnings.push_back(w);
    return json_response(200, {{"plan", plan_json(spec)},
                               {"duration_s", plan.duration_s()},
                               {"rate_hz", rate},
                               {"samples", ankle::json::trajectory_columns(plan, kin, rate)},
                               {"metrics", ankle::json::metrics(metrics)},
                               {"violations", ankle::json::timed_violations(violations)},
                               {"warnings", warnings}});
  }
  if (is({"sessions"})) {
    if (m == "GET") {
      std::optional<std::int64_t> patient;
      if (r.query.count("patient_id") != 0) patient = id_of(r.query.at("patient_id"), "patient");
      return json_response(200, store_.sessions(patient));
    }
    method("POST");
    need(Role::therapist);
    const json body = parse_body(r);
    if (!body.contains("patient_id") || !body["patient_id"].is_number_integer())
      fail(body.contains("patient_id") ? 400 : 422,
           body.contains("patient_id") ? "invalid_type" : "missing_field",
           "patient_id must be an integer", "patient_id");
    const std::int64_t patient_id = body["patient_id"];
    const auto patient = store_.patient(patient_id);
    if (!patient) fail(404, "not_found", "no such patient");
    if (!body.contains("plan")) fail(422, "missing_field", "plan is required", "plan");
    const core::PlanSpec spec = plan_from_json(body["plan"]);
    const core::Plan plan = build_plan(spec, options_.max_session_s);
    const safety::SafetyLimits limits = patient_limits(*patient, device_.device_limits());
    const auto violations =
        plan_violations(plan, device_.kinematics(), limits, options_.plan_margin_deg);
    if (!violations.empty()) return out_of_limits(violations);
    SessionNotes notes;
    merge_session_notes(body, notes);  // checked before anything is stored
    const json created = store_.add_session(patient_id, plan_json(spec));
    const std::int64_t id = created["id"].get<std::int64_t>();
    if (!notes.notes.empty() || notes.pain_before || notes.pain_after)
      store_.set_session_notes(id, notes.notes, notes.pain_before, notes.pain_after);
    return json_response(201, *store_.session(id));
  }
  if (is({"sessions", "*"}) && m == "PATCH") {
    // The clinical record of a session, in any state (pain after comes after the end).
    need(Role::therapist);
    const std::int64_t id = id_of(p[1], "session");
    const auto s = store_.session(id);
    if (!s) fail(404, "not_found", "no such session");
    const json body = parse_body(r);
    SessionNotes notes = session_notes(*s);
    merge_session_notes(body, notes);
    store_.set_session_notes(id, notes.notes, notes.pain_before, notes.pain_after);
    return json_response(200, *store_.session(id));
  }
  if (is({"sessions", "*"}) || is({"sessions", "*", "telemetry.csv"})) {
    method("GET");
    const std::int64_t id = id_of(p[1], "session");
    auto s = store_.session(id);
    if (!s) fail(404, "not_found", "no such session");
    if (p.size() == 2) return json_response(200, *s);
    std::vector<control::CsvRow> rows;
    for (const store::TelemetryRow& t : store_.telemetry(id)) {
      control::CsvRow c;
      c.t_s = t.t_s;
      c.angle_rad = core::deg_to_rad(t.measured_deg);
      for (std::size_t i = 0; i < 3; ++i) {
        c.displacement_m[i] = t.d_mm[i] * 1e-3;
        c.force_n[i] = t.f_n[i];
      }
      c.state = t.state;
      rows.push_back(std::move(c));
    }
    HttpResponse res{200, "text/csv; charset=utf-8", control::telemetry_csv(rows, 50.0), {}};
    res.headers.emplace_back("Content-Disposition",
                             "attachment; filename=\"session-" + std::to_string(id) + ".csv\"");
    return res;
  }
  if (is({"sessions", "*", "*"})) {
    method("POST");
    need(Role::therapist);
    const std::int64_t id = id_of(p[1], "session");
    auto s = store_.session(id);
    if (!s) fail(404, "not_found", "no such session");
    const std::string& action = p[2];
    if (action == "start") {
      if ((*s)["state"] != "created")
        fail(409, "wrong_state",
             "the session is " + (*s)["state"].get<std::string>() + ": create a new one");
      const core::PlanSpec spec = plan_from_json((*s)["plan"]);
      const auto patient = store_.patient((*s)["patient_id"].get<std::int64_t>());
      if (!patient) fail(404, "not_found", "the session's patient is gone");
      // The patient's limits may have been lowered since the session was created.
      auto plan = std::make_unique<core::Plan>(build_plan(spec, options_.max_session_s));
      const safety::SafetyLimits limits = patient_limits(*patient, device_.device_limits());
      const auto violations =
          plan_violations(*plan, device_.kinematics(), limits, options_.plan_margin_deg);
      if (!violations.empty()) return out_of_limits(violations);
      const CommandResult res =
          device_.start_session(id, std::move(plan), limits,
                                {(*patient)["id"].get<std::int64_t>(),
                                 (*patient)["pseudonym"].get<std::string>(), user->name});
      if (!res.accepted) fail(409, "wrong_state", state_conflict_message(res));
      auto started = *store_.session(id);
      started["state"] = std::string(control::to_string(res.state));
      return json_response(200, started);
    }
    const control::CommandKind kind = action == "pause"    ? control::CommandKind::pause
                                      : action == "resume" ? control::CommandKind::resume
                                      : action == "stop"   ? control::CommandKind::stop
                                                           : control::CommandKind::load;
    if (kind == control::CommandKind::load) fail(404, "not_found", "no such action");
    const CommandResult res = device_.session_command(id, kind);
    if (!res.accepted && !res.timed_out && device_.active_session() != id)
      fail(409, "wrong_state",
           "the session is " + store_.session(id)->value("state", std::string("unknown")) +
               ", not active");
    if (!res.accepted) fail(409, "wrong_state", state_conflict_message(res));
    if (kind == control::CommandKind::stop) store_.set_session_stopped_by(id, user->name);
    auto updated = *store_.session(id);
    updated["state"] = std::string(control::to_string(res.state));
    return json_response(200, updated);
  }
  fail(404, "not_found", "no such endpoint");
}

std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> Api::accept_websocket(
    const HttpRequest& r) {
  if (r.path != "/api/v1/ws") return {error({404, "not_found", "no such endpoint", {}}), nullptr};
  if (!r.origin.empty()) {
    const bool same = r.origin == "http://" + r.host || r.origin == "https://" + r.host;
    const bool allowed = std::find(options_.allowed_origins.begin(), options_.allowed_origins.end(),
                                   r.origin) != options_.allowed_origins.end();
    if (!same && !allowed) return {error({403, "bad_origin", "origin not allowed", {}}), nullptr};
  }
  const auto it = r.query.find("ticket");
  if (it == r.query.end()) return {error({401, "unauthorized", "missing ticket", {}}), nullptr};
  store::User user;
  std::string token;
  {
    const std::lock_guard lock(mutex_);
    const auto t = tickets_.find(it->second);
    if (t == tickets_.end() || t->second.expires < std::chrono::steady_clock::now()) {
      if (t != tickets_.end()) tickets_.erase(t);
      return {error({401, "unauthorized", "invalid or expired ticket", {}}), nullptr};
    }
    user = t->second.user;
    token = t->second.token;
    tickets_.erase(t);  // single use
  }
  // A ticket is worth no more than the token it came from (logged out, expired: refused).
  if (!store_.user_for_token(token))
    return {error({401, "unauthorized", "the ticket's token has expired or was revoked", {}}),
            nullptr};
  /// One per connection: who it is, for the hub.
  class Connection final : public WsHandler {
   public:
    Connection(std::shared_ptr<WsHub> hub, store::User user)
        : hub_(std::move(hub)), user_(std::move(user)) {}
    void on_open(const std::shared_ptr<WsConnection>& c) override { hub_->open(c, user_); }
    void on_message(const std::shared_ptr<WsConnection>& c, const std::string& t) override {
      hub_->on_message(c, t);
    }
    void on_close(const std::shared_ptr<WsConnection>& c) override { hub_->on_close(c); }

   private:
    std::shared_ptr<WsHub> hub_;
    store::User user_;
  };
  return {std::nullopt, std::make_shared<Connection>(hub_, user)};
}

}  // namespace ankle::daemon
