#include "ankle/daemon/api.hpp"

#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "ankle/control/telemetry_csv.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/motion_series.hpp"
#include "ankle/core/units.hpp"
#include "ankle/daemon/log.hpp"
#include "ankle/json/core_json.hpp"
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
  json j = json::parse(r.body, nullptr, false);
  if (j.is_discarded()) fail(400, "bad_json", "the body is not valid JSON");
  if (!j.is_object()) fail(400, "bad_json", "the body must be a JSON object");
  return j;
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
  s.cycles = integer(p, "cycles", 1, 10000, false, 1);
  s.hold_s = number(p, "hold_s", 0.0, 600.0, false, 0.0);
  s.warmup_cycles = integer(p, "warmup_cycles", 0, 10000, false, 0);
  if (p.contains("warmup_start_fraction"))
    s.warmup_start_fraction = number(p, "warmup_start_fraction", 0.0, 1.0, true);
  return s;
}

core::Plan build_plan(const core::PlanSpec& spec) {
  try {
    return core::Plan(spec);
  } catch (const core::PlanError& e) {
    fail(422, "invalid_plan", e.what(), e.field());
  }
}

const std::vector<std::pair<const char*, double core::RomLimits::*>>& rom_fields() {
  static const std::vector<std::pair<const char*, double core::RomLimits::*>> kFields = {
      {"plantarflexion", &core::RomLimits::plantarflexion_rad},
      {"dorsiflexion", &core::RomLimits::dorsiflexion_rad},
      {"inversion", &core::RomLimits::inversion_rad},
      {"eversion", &core::RomLimits::eversion_rad},
      {"adduction", &core::RomLimits::adduction_rad},
      {"abduction", &core::RomLimits::abduction_rad}};
  return kFields;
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
    const bool known = std::any_of(rom_fields().begin(), rom_fields().end(),
                                   [&](const auto& f) { return it.key() == f.first; });
    if (!known)
      fail(422, "unknown_field", "rom_limits_deg." + it.key() + " is not a ROM limit",
           "rom_limits_deg." + it.key());
  }
  for (const auto& [name, member] : rom_fields()) {
    const double device_deg = core::rad_to_deg(device.rom.*member);
    rom[name] = number(given, name, 0.0, device_deg, false, device_deg, "rom_limits_deg.");
  }
  out["rom_limits_deg"] = rom;
  out["force_limit_n"] = number(in, "force_limit_n", 1.0, device.force_n, false, device.force_n);
  return out;
}

safety::SafetyLimits patient_limits(const json& patient, const safety::SafetyLimits& device) {
  safety::SafetyLimits l = device;
  for (const auto& [name, member] : rom_fields())
    l.rom.*member = core::deg_to_rad(
        patient["rom_limits_deg"].value(name, core::rad_to_deg(device.rom.*member)));
  l.force_n = patient.value("force_limit_n", device.force_n);
  return device.narrowed_by(l);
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

  void on_close(const std::shared_ptr<WsConnection>& c) override {
    const std::lock_guard lock(mutex_);
    // The controlling tablet vanishing is what the dead-man is for: the loop keeps expecting
    // keep-alives and pauses 2 s after the last one. Another tablet may take control.
    if (controller_ == c.get()) controller_ = nullptr;
    clients_.erase(c.get());
  }

  void on_message(const std::shared_ptr<WsConnection>& c, const std::string& text) override {
    const json msg = json::parse(text, nullptr, false);
    if (msg.is_discarded() || !msg.is_object())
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
      lock.unlock();
      if (controlling) device_.keepalive();
      return reply(c, id, {{"controlling", controlling}});
    }
    if (method == "take_control") {
      if (client.user.role == Role::observer)
        return reply_error(c, id, -32003, "observers cannot control the device", lock);
      if (controller_ != nullptr && controller_ != c.get())
        return reply_error(c, id, -32004, "another tablet controls the device", lock);
      controller_ = c.get();
      lock.unlock();
      device_.set_controlling_client(true);
      return reply(c, id, {{"controlling", true}});
    }
    if (method == "release_control") {
      const bool was = controller_ == c.get();
      if (was) controller_ = nullptr;
      lock.unlock();
      if (was) device_.set_controlling_client(false);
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
      (m == "GET" && p == std::vector<std::string>{"metrics"});
  return heavy ? Lane::heavy : Lane::light;
}

bool Api::authenticated(const HttpRequest& r) {
  const std::string prefix = "Bearer ";
  if (r.authorization.rfind(prefix, 0) != 0) return false;
  return store_.user_for_token(r.authorization.substr(prefix.size())).has_value();
}

std::string Api::estop_user(const HttpRequest& r) {
  const std::string prefix = "Bearer ";
  if (r.authorization.empty()) return "-";
  if (r.authorization.rfind(prefix, 0) != 0) return "?";
  const auto user = store_.cached_user_for_token(r.authorization.substr(prefix.size()));
  return user ? user->name : "?";
}

struct Api::Auth {
  store::User user;
  std::string token;
};

HttpResponse Api::handle(const HttpRequest& r) {
  try {
    if (r.path.rfind("/api/", 0) == 0 || r.path == "/api") return route(r);
    return serve_static(r);
  } catch (const ApiError& e) {
    return error(e);
  } catch (const store::StoreError& e) {
    return error({409, "conflict", e.what(), {}});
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

HttpResponse Api::route(const HttpRequest& r) {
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
    return {200, "application/json", std::string(kOpenApiJson), {}};
  }
  if (is({"auth", "login"})) {
    if (m != "POST") fail(405, "method_not_allowed", "POST only");
    const json body = parse_body(r);
    const std::string name = text(body, "username", 64, true);
    const std::string password = text(body, "password", 1024, true);
    const auto now = std::chrono::steady_clock::now();
    {
      const std::lock_guard lock(mutex_);
      // Per user name, and (four times as many) per address: guessing one account and
      // spraying many both stop; one clumsy user does not lock out the ward's tablets.
      const std::pair<std::string, int> keys[] = {
          {"user:" + name, options_.login_failures_per_minute},
          {"addr:" + r.remote, 4 * options_.login_failures_per_minute}};
      for (const auto& [key, limit] : keys) {
        auto& f = login_failures_[key];
        f.erase(std::remove_if(f.begin(), f.end(),
                               [&](auto t) { return now - t > std::chrono::minutes(1); }),
                f.end());
        if (static_cast<int>(f.size()) >= limit)
          fail(429, "too_many_attempts", "too many failed logins: wait a minute");
      }
    }
    const auto user = store_.check_password(name, password);
    if (!user) {
      const std::lock_guard lock(mutex_);
      login_failures_["addr:" + r.remote].push_back(now);
      login_failures_["user:" + name].push_back(now);
      log::warn("login_failed", {{"remote", r.remote}});
      fail(401, "bad_credentials", "wrong user name or password");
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
    log::warn("estop", {{"remote", r.remote}, {"user", estop_user(r)}});
    return json_response(200, {{"ok", true}});
  }

  // --- Everything else needs a token.
  const std::string prefix = "Bearer ";
  if (r.authorization.rfind(prefix, 0) != 0) fail(401, "unauthorized", "missing bearer token");
  const std::string token = r.authorization.substr(prefix.size());
  const auto user = store_.user_for_token(token);
  if (!user) fail(401, "unauthorized", "invalid or expired token");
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
    return json_response(200, {{"ok", true}});
  }
  if (is({"auth", "ws-ticket"})) {
    method("POST");
    const std::string ticket = random_hex(24);
    const std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    for (auto it = tickets_.begin(); it != tickets_.end();)
      it = it->second.expires < now ? tickets_.erase(it) : std::next(it);
    tickets_[ticket] = {*user, now + std::chrono::milliseconds(
                                         static_cast<int>(options_.ticket_lifetime_s * 1000))};
    return json_response(200, {{"ticket", ticket}, {"expires_in_s", options_.ticket_lifetime_s}});
  }
  if (is({"device"})) {
    method("GET");
    return json_response(200, device_.device_json());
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
    auto updated = store_.update_patient(id, normalise_patient(merged, device_.device_limits()));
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
    (void)build_plan(spec);
    return json_response(201, store_.add_plan(id, plan_json(spec)));
  }
  if (is({"plans", "preview"})) {
    method("POST");
    const json body = parse_body(r);
    const core::PlanSpec spec = plan_from_json(body.contains("plan") ? body["plan"] : body);
    const core::Plan plan = build_plan(spec);
    safety::SafetyLimits limits = device_.device_limits();
    if (body.contains("patient_id")) {
      if (!body["patient_id"].is_number_integer())
        fail(400, "invalid_type", "patient_id must be an integer", "patient_id");
      const auto patient = store_.patient(body["patient_id"].get<std::int64_t>());
      if (!patient) fail(404, "not_found", "no such patient");
      limits = patient_limits(*patient, limits);
    }
    if (plan.duration_s() > 3600.0)
      fail(422, "out_of_range", "a preview covers at most one hour", "cycles");
    const core::Kinematics& kin = device_.kinematics();
    const auto violations = core::check_plan(
        plan, kin, limits.rom, {limits.angular_speed_rad_s, limits.angular_accel_rad_s2});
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
    const core::Plan plan = build_plan(spec);
    const safety::SafetyLimits limits = patient_limits(*patient, device_.device_limits());
    const auto violations =
        core::check_plan(plan, device_.kinematics(), limits.rom,
                         {limits.angular_speed_rad_s, limits.angular_accel_rad_s2});
    if (!violations.empty()) {
      json e = {{"error",
                 {{"code", "plan_out_of_limits"},
                  {"message", "the plan leaves the patient's or the device's limits"},
                  {"field", "plan"},
                  {"violations", ankle::json::timed_violations(violations)}}}};
      return json_response(422, e);
    }
    return json_response(201, store_.add_session(patient_id, plan_json(spec)));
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
      const CommandResult res = device_.start_session(
          id, std::make_unique<core::Plan>(spec), patient_limits(*patient, device_.device_limits()),
          (*patient)["pseudonym"].get<std::string>());
      if (!res.accepted) fail(409, "wrong_state", state_conflict_message(res));
      return json_response(200, *store_.session(id));
    }
    const control::CommandKind kind = action == "pause"    ? control::CommandKind::pause
                                      : action == "resume" ? control::CommandKind::resume
                                      : action == "stop"   ? control::CommandKind::stop
                                                           : control::CommandKind::load;
    if (kind == control::CommandKind::load) fail(404, "not_found", "no such action");
    if (device_.active_session() != id)
      fail(409, "wrong_state",
           "the session is " + (*s)["state"].get<std::string>() + ", not running");
    const CommandResult res = device_.command(kind);
    if (!res.accepted) fail(409, "wrong_state", state_conflict_message(res));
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
  {
    const std::lock_guard lock(mutex_);
    const auto t = tickets_.find(it->second);
    if (t == tickets_.end() || t->second.expires < std::chrono::steady_clock::now()) {
      if (t != tickets_.end()) tickets_.erase(t);
      return {error({401, "unauthorized", "invalid or expired ticket", {}}), nullptr};
    }
    user = t->second.user;
    tickets_.erase(t);  // single use
  }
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
