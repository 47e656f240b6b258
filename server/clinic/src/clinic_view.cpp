// The clinic view's routes (clinic_view.hpp, docs/clinic.md): POST /records/v1/auth/login and
// /auth/logout with the tablet's rules, and the clinic's JSON, each from the records database
// in one read-only transaction (PostgreSQL writes the JSON: clinic_queries.hpp); every other
// path is a file of the tablet's web/ tree, "/" the clinic page (web/clinic/index.html).
#include "ankle/clinic/clinic_view.hpp"

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <pqxx/connection>
#include <pqxx/result>
#include <pqxx/transaction>
#include <utility>

#include "ankle/api/login.hpp"
#include "ankle/api/static_files.hpp"
#include "ankle/config/shipped_files.hpp"
#include "ankle/http/http_server.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/store/store.hpp"
#include "clinic_fhir.hpp"
#include "clinic_queries.hpp"

namespace ankle::clinic {
namespace {

using daemon::HttpRequest;
using daemon::HttpResponse;
using daemon::routes::bearer_token;
using daemon::routes::error_response;
using daemon::routes::issue_login;
using daemon::routes::login_busy;
using json::ApiError;
using json::fail;

// Not the robot's /api/v1 (docs/openapi.json): another host, another API.
constexpr const char* kApi = "/records/v1";

HttpResponse json_text(unsigned status, std::string body) {
  return {status, "application/json", std::move(body), {}};
}

}  // namespace

struct ClinicView::Impl {
  explicit Impl(const ClinicViewOptions& o) : options(o), accounts(o.accounts_file) {
    if (options.web_dir.empty()) options.web_dir = config::shipped_web_dir().string();
    daemon::ServerOptions server;
    server.host = o.host;
    server.port = o.port;
    server.reserve_paths = {std::string(kApi) + "/health"};
    server.io_nice = 0;  // no e-stop here: nothing needs the I/O threads above the rest
    http = std::make_unique<daemon::HttpServer>(
        server, daemon::HttpApp{.handle = [this](const HttpRequest& r) { return handle(r); },
                                .lane = {},
                                .answer_at_once = {},
                                .authenticated = {},
                                .ws_accept = {}});
  }

  HttpResponse handle(const HttpRequest& r) {
    try {
      return route(r);
    } catch (const ApiError& e) {
      return error_response(e);
    } catch (const pqxx::broken_connection&) {
      return error_response(
          {503, "records_unavailable", "the records database is unreachable", {}});
    }
  }

  HttpResponse route(const HttpRequest& r) {
    const std::string& p = r.path;
    if (p.rfind(std::string(kApi) + "/", 0) != 0) return page(r);
    if (p == std::string(kApi) + "/health") return json_text(200, R"({"ok":true})");
    if (p == std::string(kApi) + "/auth/login") {
      if (r.method != "POST") fail(405, "method_not_allowed", "POST only");
      return login(r);
    }
    const store::User user = authenticate(r);
    if (p == std::string(kApi) + "/auth/logout") {
      if (r.method != "POST") fail(405, "method_not_allowed", "POST only");
      accounts.revoke_token(bearer_token(r));
      return json_text(200, R"({"ok":true})");
    }
    if (r.method != "GET") fail(405, "method_not_allowed", "GET only");
    const std::string clinic = std::string(kApi) + "/clinic/";
    if (p == clinic + "robots") return query(queries::kRobots);
    if (p == clinic + "sessions") return sessions_of_day(r);
    if (p == clinic + "patients") return query(queries::kPatients);
    if (const auto pseudonym = patient_of(p, clinic + "patients/", "/progress"))
      return query(queries::kProgress, *pseudonym);
    if (const auto pseudonym = patient_of(p, clinic + "patients/", "/fhir")) {
      // A therapist's export, as on the robot: it carries every session of the patient.
      if (user.role == store::Role::observer) fail(403, "forbidden", "needs the therapist role");
      return fhir(*pseudonym);
    }
    fail(404, "not_found", "no such resource");
  }

  /// The normalised pseudonym of `path` = `prefix` PSEUDONYM `suffix`; 404 when it is none.
  static std::optional<std::string> patient_of(const std::string& path, const std::string& prefix,
                                               const std::string& suffix) {
    if (path.rfind(prefix, 0) != 0 || path.size() <= prefix.size() + suffix.size() ||
        path.compare(path.size() - suffix.size(), suffix.size(), suffix) != 0)
      return std::nullopt;
    auto normal = json::normalise_pseudonym(
        path.substr(prefix.size(), path.size() - prefix.size() - suffix.size()));
    if (!normal) fail(404, "not_found", "no such patient");
    return normal;
  }

  /// The patient's FHIR export from the central record (clinic_fhir.hpp), as a file.
  HttpResponse fhir(const std::string& pseudonym) {
    pqxx::connection connection(options.database);
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    auto bundle = clinic_fhir_bundle(connection, pseudonym, now);
    if (!bundle) fail(404, "not_found", "no such patient");
    HttpResponse res{200, "application/fhir+json", std::move(*bundle), {}};
    // A header carries ASCII: a pseudonym of other letters names no file.
    const bool ascii = std::all_of(pseudonym.begin(), pseudonym.end(),
                                   [](char ch) { return static_cast<unsigned char>(ch) < 0x80; });
    res.headers.emplace_back(
        "Content-Disposition",
        "attachment; filename=\"patient-" + (ascii ? pseudonym : "clinic") + "-fhir.json\"");
    return res;
  }

  /// The page and its files: the tablet's tree read-only with its security headers; "/" is
  /// the clinic's page, not the tablet's.
  HttpResponse page(const HttpRequest& r) const {
    if (r.path != "/") return daemon::routes::serve_static(options.web_dir, r);
    HttpRequest index = r;
    index.path = "/clinic/index.html";
    return daemon::routes::serve_static(options.web_dir, index);
  }

  /// The tablet's login and its rules (ankle/api/login.hpp).
  HttpResponse login(const HttpRequest& r) {
    const nlohmann::json body = json::parse_body(r.body);
    const std::string name = json::text(body, "username", 64, true);
    const std::string password = json::text(body, "password", 1024, true);
    const auto user =
        logins.check(accounts, name, password, r.remote, options.login_failures_per_minute);
    return user ? issue_login(accounts, *user, options.token_lifetime_s) : login_busy();
  }

  store::User authenticate(const HttpRequest& r) {
    const std::string token = bearer_token(r);
    if (token.empty()) fail(401, "unauthorized", "missing bearer token");
    const auto user = accounts.user_for_token(token);
    if (!user) fail(401, "unauthorized", "invalid or expired token");
    return *user;
  }

  /// ?day=<Unix s> (default now) in ?tz=<IANA zone> (default UTC).
  HttpResponse sessions_of_day(const HttpRequest& r) {
    double day =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    if (const auto it = r.query.find("day"); it != r.query.end()) {
      try {
        std::size_t used = 0;
        day = std::stod(it->second, &used);
        if (used != it->second.size()) throw std::invalid_argument("trailing");
      } catch (const std::exception&) {
        fail(400, "invalid", "day: a Unix time in seconds", "day");
      }
    }
    std::string zone = "UTC";
    if (const auto it = r.query.find("tz"); it != r.query.end()) zone = it->second;
    try {
      return query(queries::kSessionsOfDay, day, zone);
    } catch (const pqxx::data_exception&) {
      fail(400, "invalid", "tz: an IANA time zone (Europe/Rome)", "tz");
    }
  }

  template <typename... Params>
  HttpResponse query(const char* sql, Params&&... params) {
    pqxx::connection connection(options.database);
    pqxx::read_transaction t(connection);
    const pqxx::result r = t.exec_params(sql, std::forward<Params>(params)...);
    return json_text(200, r[0][0].c_str());
  }

  ClinicViewOptions options;
  store::Store accounts;
  daemon::routes::LoginDesk logins;
  std::unique_ptr<daemon::HttpServer> http;
};

ClinicView::ClinicView(const ClinicViewOptions& options) : impl_(std::make_unique<Impl>(options)) {}

ClinicView::~ClinicView() = default;

std::uint16_t ClinicView::port() const {
  return impl_->http->port();
}

void ClinicView::stop() {
  impl_->http->stop();
}

void add_clinic_user(const std::string& accounts_file, const std::string& name,
                     const std::string& role, const std::string& password) {
  const auto parsed = store::role_from_string(role);
  if (!parsed) throw std::invalid_argument("role: therapist, observer or admin");
  store::Store accounts(accounts_file);
  (void)accounts.add_user(name, *parsed, password);
}

}  // namespace ankle::clinic
