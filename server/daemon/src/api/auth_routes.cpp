// POST /auth/login, /auth/logout and /auth/ws-ticket: tokens, the login back-off per (user,
// address) and the single-use WebSocket tickets (docs/security.md).
#include <sodium.h>

#include <algorithm>

#include "ankle/daemon/log.hpp"
#include "api/routes.hpp"

namespace ankle::daemon::routes {
namespace {

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> raw(bytes);
  randombytes_buf(raw.data(), raw.size());
  std::string hex(bytes * 2 + 1, '\0');
  sodium_bin2hex(hex.data(), hex.size(), raw.data(), raw.size());
  hex.pop_back();
  return hex;
}

HttpResponse login(Call& c) {
  const HttpRequest& r = c.request;
  const json body = ankle::json::parse_body(r.body);
  const std::string name = ankle::json::text(body, "username", 64, true);
  const std::string password = ankle::json::text(body, "password", 1024, true);
  c.audit.username = name;
  const auto now = std::chrono::steady_clock::now();
  // Failures count per (user, address): a stranger guessing from elsewhere cannot lock a
  // ward's tablet out of its account.
  const std::string key = name + '\n' + r.remote;
  c.api.logins.check(key, now);
  const auto user = c.api.store.check_password(name, password);
  if (!user) {
    // The wait counts from the answer, not the request: checking a password takes time
    // (argon2, longer on a loaded machine), and the next guess comes after the answer.
    c.api.logins.failed(key, std::chrono::steady_clock::now(),
                        c.api.options.login_failures_per_minute);
    log::warn("login_failed", {{"user", name}, {"remote", r.remote}});
    fail(401, "bad_credentials", "wrong user name or password");
  }
  c.api.logins.succeeded(key);
  const store::IssuedToken t = c.api.store.issue_token(*user, c.api.options.token_lifetime_s);
  return json_response(200, {{"token", t.token},
                             {"role", std::string(store::to_string(user->role))},
                             {"username", user->name},
                             {"expires_at", t.expires_at}});
}

HttpResponse logout(Call& c) {
  c.api.store.revoke_token(c.token);
  c.api.tickets.revoke(c.token);  // its WebSocket tickets die with it
  return json_response(200, {{"ok", true}});
}

HttpResponse ws_ticket(Call& c) {
  const double lifetime_s = c.api.options.ticket_lifetime_s;
  const std::string ticket = c.api.tickets.issue(*c.user, c.token, lifetime_s);
  return json_response(200, {{"ticket", ticket}, {"expires_in_s", lifetime_s}});
}

}  // namespace

void LoginThrottle::check(const std::string& key, std::chrono::steady_clock::time_point now) {
  const std::lock_guard lock(mutex_);
  const auto it = failures_.find(key);
  if (it != failures_.end() && now < it->second.blocked_until) {
    const auto wait_s =
        std::chrono::duration_cast<std::chrono::seconds>(it->second.blocked_until - now).count() +
        1;
    fail(429, "too_many_attempts",
         "too many failed logins from this address: wait " + std::to_string(wait_s) + " s");
  }
}

void LoginThrottle::failed(const std::string& key, std::chrono::steady_clock::time_point now,
                           int failures_per_minute) {
  // Past the allowance each further failure doubles the wait (1 s, 2 s, ... up to 5 min).
  const std::lock_guard lock(mutex_);
  if (failures_.size() > 10000) failures_.clear();  // bounded memory
  Failures& f = failures_[key];
  if (now - f.last > std::chrono::minutes(15)) f.count = 0;
  f.last = now;
  ++f.count;
  const int over = f.count - failures_per_minute;
  if (over >= 0)
    f.blocked_until =
        now + std::min<std::chrono::seconds>(std::chrono::seconds(1LL << std::min(over, 9)),
                                             std::chrono::minutes(5));
}

void LoginThrottle::succeeded(const std::string& key) {
  const std::lock_guard lock(mutex_);
  failures_.erase(key);
}

std::string Tickets::issue(const store::User& user, const std::string& token, double lifetime_s) {
  std::string ticket = random_hex(24);
  const std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  for (auto it = tickets_.begin(); it != tickets_.end();)
    it = it->second.expires < now ? tickets_.erase(it) : std::next(it);
  if (tickets_.size() >= 1000) fail(429, "too_many_tickets", "too many unused tickets");
  tickets_[ticket] = {user, token,
                      now + std::chrono::milliseconds(static_cast<int>(lifetime_s * 1000))};
  return ticket;
}

std::optional<std::pair<store::User, std::string>> Tickets::take(const std::string& ticket) {
  const std::lock_guard lock(mutex_);
  const auto t = tickets_.find(ticket);
  if (t == tickets_.end() || t->second.expires < std::chrono::steady_clock::now()) {
    if (t != tickets_.end()) tickets_.erase(t);
    return std::nullopt;
  }
  std::pair<store::User, std::string> out{t->second.user, t->second.token};
  tickets_.erase(t);  // single use
  return out;
}

void Tickets::revoke(const std::string& token) {
  const std::lock_guard lock(mutex_);
  for (auto it = tickets_.begin(); it != tickets_.end();)
    it = it->second.token == token ? tickets_.erase(it) : std::next(it);
}

void add_auth_routes(Router& router) {
  router.add("POST", {"auth", "login"}, Lane::light, login, Access::open);
  router.add("POST", {"auth", "logout"}, Lane::light, logout);
  router.add("POST", {"auth", "ws-ticket"}, Lane::light, ws_ticket);
}

}  // namespace ankle::daemon::routes
