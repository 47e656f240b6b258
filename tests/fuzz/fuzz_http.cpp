// libFuzzer target: the HTTP request path behind the Beast server (http_server.cpp hands the
// API plain HttpRequest values): Api::lane and Api::handle, that is the router, the token and
// role checks, JSON body decoding and validation, the store, device commands and static files,
// against the simulated device and a store in a temporary directory. Built and run by
// scripts/fuzz-http.sh.
//
// Input: byte 0 picks the method, byte 1 the credentials (none, garbage, observer, therapist),
// then "TARGET\nBODY": the target is split at '?' into the path and a query of k=v&k=v.
// Checks: no exception escapes handle() (the server would answer 500), no 500, every error
// is the JSON error shape, and the I/O-thread lane holds the e-stop only.
//
// Bounds, so that a run measures the request path and not the plan sampler: plans longer than
// kMaxPlanS are skipped (the plan duration bound is the API's; until it answers
// 422 by itself, a 10-hour plan takes seconds to check); no admin token, so POST /users, whose
// every call hashes a password (argon2, ~0.2 s), stays a 403; max_len is set by the script.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "ankle/api/api.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/core/units.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"

namespace {

using ankle::daemon::HttpRequest;
using ankle::daemon::HttpResponse;
using ankle::daemon::Lane;
using nlohmann::json;

constexpr double kMaxPlanS = 120.0;
/// The store grows with every accepted POST; a fresh one every so many inputs keeps list
/// routes as fast at the end of a long run as at its start.
constexpr int kInputsPerWorld = 20000;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_http: check failed: %s\n", what);
    std::abort();
  }
}

/// The simulated device, a temporary store and the API over them, with a token per role.
struct World {
  std::filesystem::path dir;
  std::unique_ptr<ankle::store::Store> store;
  std::unique_ptr<ankle::daemon::DeviceService> device;
  std::unique_ptr<ankle::daemon::Api> api;
  std::string observer, therapist;

  World() {
    // On tmpfs where there is one: the store's commits would otherwise wait for the disk.
    char shm[] = "/dev/shm/ankle-fuzz-http-XXXXXX";
    char tmp[] = "/tmp/ankle-fuzz-http-XXXXXX";
    const char* made = mkdtemp(shm);
    if (made == nullptr) made = mkdtemp(tmp);
    check(made != nullptr, "mkdtemp");
    dir = made;
    std::filesystem::create_directories(dir / "web");
    std::FILE* f = std::fopen((dir / "web" / "index.html").c_str(), "w");
    check(f != nullptr, "web/index.html");
    std::fputs("<!doctype html><title>ankle</title>", f);
    std::fclose(f);
    store = std::make_unique<ankle::store::Store>((dir / "ankled.db").string());
    const auto obs = store->add_user("observer", ankle::store::Role::observer, "observer-pass");
    const auto ther = store->add_user("therapist", ankle::store::Role::therapist, "therapist-pass");
    observer = store->issue_token(obs, 3600.0).token;
    therapist = store->issue_token(ther, 3600.0).token;
    ankle::daemon::DeviceOptions d;
    ankle::control::LoopOptions lo;
    lo.try_sched_fifo = false;
    lo.lock_memory = false;
    device = std::make_unique<ankle::daemon::DeviceService>(d, lo, *store);
    ankle::daemon::ApiOptions ao;
    ao.web_dir = (dir / "web").string();
    api = std::make_unique<ankle::daemon::Api>(*device, *store, ao);
  }
  ~World() {
    api.reset();
    device.reset();
    store.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  World(const World&) = delete;
  World& operator=(const World&) = delete;
};

std::unique_ptr<World> g_world;
int g_inputs = 0;

/// Whether `body` holds a plan (at the top or under "plan") longer than kMaxPlanS, read with
/// the API's field names and defaults. Anything the API would refuse anyway passes.
bool too_long_plan(const std::string& body) {
  const json b = json::parse(body, nullptr, false);
  if (b.is_discarded() || !b.is_object()) return false;
  const json& p = b.contains("plan") ? b["plan"] : b;
  if (!p.is_object()) return false;
  auto num = [&](const char* k, double fallback) {
    return p.contains(k) && p[k].is_number() ? p[k].get<double>() : fallback;
  };
  ankle::core::PlanSpec s;
  if (p.contains("profile") && p["profile"].is_string())
    if (auto k = ankle::core::profile_from_string(p["profile"].get<std::string>())) s.profile = *k;
  s.amplitude_rad = ankle::core::deg_to_rad(num("amplitude_deg", 0.0));
  if (p.contains("amplitude_neg_deg") && p["amplitude_neg_deg"].is_number())
    s.amplitude_neg_rad = ankle::core::deg_to_rad(num("amplitude_neg_deg", 0.0));
  s.omega_max_rad_s = ankle::core::deg_to_rad(num("omega_max_deg_s", 0.0));
  s.ramp_s = num("ramp_s", 0.0);
  const double cycles = num("cycles", 1.0), warmup = num("warmup_cycles", 0.0);
  if (!(cycles >= 1 && cycles <= 10000) || !(warmup >= 0 && warmup <= 10000)) return false;
  s.cycles = static_cast<int>(cycles);
  s.warmup_cycles = static_cast<int>(warmup);
  s.hold_s = num("hold_s", 0.0);
  s.warmup_start_fraction = num("warmup_start_fraction", 0.5);
  try {
    return !(ankle::core::Plan(s).duration_s() <= kMaxPlanS);
  } catch (const std::exception&) {
    return false;  // the API refuses it with 422
  }
}

bool is_json_error(const HttpResponse& r) {
  const json j = json::parse(r.body, nullptr, false);
  return !j.is_discarded() && j.is_object() && j.contains("error") && j["error"].is_object() &&
         j["error"].contains("code") && j["error"]["code"].is_string() &&
         j["error"].contains("message") && j["error"]["message"].is_string();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return -1;
  if (!g_world || ++g_inputs % kInputsPerWorld == 0) {
    g_world.reset();
    g_world = std::make_unique<World>();
  }
  static const char* const kMethods[] = {"GET", "POST", "PATCH", "PUT", "DELETE", "HEAD"};
  HttpRequest r;
  r.method = data[0] < 6 * 40 ? kMethods[data[0] % 6] : std::string(1, static_cast<char>(data[0]));
  switch (data[1] % 4) {
    case 0:
      break;
    case 1:
      r.authorization = "Bearer 0123";
      break;
    case 2:
      r.authorization = "Bearer " + g_world->observer;
      break;
    default:
      r.authorization = "Bearer " + g_world->therapist;
  }
  const std::string_view rest(reinterpret_cast<const char*>(data) + 2, size - 2);
  const auto nl = rest.find('\n');
  const std::string_view target = rest.substr(0, nl);
  r.body = nl == std::string_view::npos ? std::string() : std::string(rest.substr(nl + 1));
  const auto q = target.find('?');
  r.path = std::string(target.substr(0, q));
  if (q != std::string_view::npos) {
    std::string_view query = target.substr(q + 1);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      const auto eq = pair.find('=');
      r.query[std::string(pair.substr(0, eq))] =
          eq == std::string_view::npos ? std::string() : std::string(pair.substr(eq + 1));
      if (amp == std::string_view::npos) break;
      query = query.substr(amp + 1);
    }
  }
  r.host = "127.0.0.1:8080";
  r.remote = "127.0.0.1";
  if (too_long_plan(r.body)) return -1;

  const Lane lane = ankle::daemon::Api::lane(r);
  HttpResponse res;
  try {
    res = g_world->api->handle(r);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_http: %s %s: exception: %s\n", r.method.c_str(), r.path.c_str(),
                 e.what());
    std::abort();
  }
  check(res.status >= 200 && res.status < 500, "status 2xx-4xx, never 500");
  if (res.status >= 400) check(is_json_error(res), "error body shape");
  if (lane == Lane::io) check(res.status == 200, "the I/O lane holds the e-stop only");
  return 0;
}
