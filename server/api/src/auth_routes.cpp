// The auth component: POST /auth/login and /auth/logout, tokens, the login back-off per (user,
// address) and per address, and the password lane (docs/security.md). The WebSocket tickets
// are the WebSocket component's (ws_routes.cpp).
#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <utility>

#include "ankle/device/log.hpp"
#include "components.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {

HttpResponse login_busy() {
  HttpResponse res =
      error_response({503, "busy", "another login is being checked: try again in a second", {}});
  res.headers.emplace_back("Retry-After", "1");
  return res;
}

namespace {

/// 429 until `blocked_until`; `whose` failures they were.
void refuse_while_blocked(const LoginGuard::Clock::time_point blocked_until,
                          LoginGuard::Clock::time_point now, const char* whose) {
  if (now >= blocked_until) return;
  const auto wait_s =
      std::chrono::duration_cast<std::chrono::seconds>(blocked_until - now).count() + 1;
  fail(429, "too_many_attempts",
       std::string("too many failed logins ") + whose + ": wait " + std::to_string(wait_s) + " s");
}

std::string pair_key(const std::string& user, const std::string& address) {
  return user + '\n' + address;
}

}  // namespace

void LoginGuard::check(const std::string& user, const std::string& address, Clock::time_point now) {
  const std::lock_guard lock(mutex_);
  const std::string key = pair_key(user, address);
  if (const auto it = pairs_.find(key); it != pairs_.end())
    refuse_while_blocked(it->second.blocked_until, now, "for this user from this address");
  // A pair that logged in from here within a day is not held up by strangers at its address.
  const auto known = logged_in_.find(key);
  if (known != logged_in_.end() && now - known->second < std::chrono::hours(24)) return;
  if (const auto it = addresses_.find(address); it != addresses_.end())
    refuse_while_blocked(it->second.blocked_until, now, "from this address");
}

void LoginGuard::count_failure(std::map<std::string, Failures>& table, const std::string& key,
                               Clock::time_point now, int allowance) {
  // Past the allowance each further failure doubles the wait (1 s, 2 s, ... up to 5 min).
  if (table.size() > 10000) table.clear();  // bounded memory
  Failures& f = table[key];
  if (now - f.last > std::chrono::minutes(15)) f.count = 0;
  f.last = now;
  ++f.count;
  const int over = f.count - allowance;
  if (over >= 0)
    f.blocked_until =
        now + std::min<std::chrono::seconds>(std::chrono::seconds(1LL << std::min(over, 9)),
                                             std::chrono::minutes(5));
}

void LoginGuard::failed(const std::string& user, const std::string& address, Clock::time_point now,
                        int pair_allowance) {
  const std::lock_guard lock(mutex_);
  count_failure(pairs_, pair_key(user, address), now, pair_allowance);
  count_failure(addresses_, address, now, kAddressAllowance);
}

void LoginGuard::refused(const std::string& address, Clock::time_point now) {
  const std::lock_guard lock(mutex_);
  count_failure(addresses_, address, now, kAddressAllowance);
}

void LoginGuard::succeeded(const std::string& user, const std::string& address,
                           Clock::time_point now) {
  const std::lock_guard lock(mutex_);
  const std::string key = pair_key(user, address);
  pairs_.erase(key);
  if (logged_in_.size() > 10000) logged_in_.clear();  // bounded memory
  logged_in_[key] = now;
}

PasswordLane::PasswordLane() : thread_([this] { work(); }) {}

PasswordLane::~PasswordLane() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool PasswordLane::run(const std::function<void()>& job) {
  std::unique_lock lock(mutex_);
  if (job_ != nullptr || stopping_) return false;
  job_ = &job;
  done_ = false;
  wake_.notify_all();
  wake_.wait(lock, [this] { return done_; });
  job_ = nullptr;
  const std::exception_ptr error = std::exchange(error_, nullptr);
  lock.unlock();
  if (error) std::rethrow_exception(error);
  return true;
}

void PasswordLane::work() {
  (void)pthread_setname_np(pthread_self(), "ankled-passwd");
  // Below the light workers (nice 0) and the I/O threads (-10), like the heavy pool (Linux: a
  // thread's nice value is its own).
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return stopping_ || (job_ != nullptr && !done_); });
    if (job_ == nullptr || done_) return;  // stopping, nothing waits
    const std::function<void()>* job = job_;
    lock.unlock();
    std::exception_ptr error;
    try {
      (*job)();
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    error_ = error;
    done_ = true;
    wake_.notify_all();
  }
}

HttpResponse AuthComponent::login(Call& c) {
  const HttpRequest& r = c.request;
  const json body = ankle::json::parse_body(r.body);
  const std::string name = ankle::json::text(body, "username", 64, true);
  const std::string password = ankle::json::text(body, "password", 1024, true);
  // Until the login succeeds the name is only what someone typed: aggregated in the audit, and
  // escaped there when it breaks the rules no account name breaks (a control character, a
  // spreadsheet formula).
  c.audit.username = store::valid_user_name(name) ? name : log::escape(name);
  c.audit.unverified_name = true;
  const auto user =
      logins_.check(c.api.store, name, password, r.remote, c.api.options.login_failures_per_minute);
  if (!user) return login_busy();
  c.audit.unverified_name = false;
  return issue_login(c.api.store, *user, c.api.options.token_lifetime_s);
}

std::optional<store::User> LoginDesk::check(store::Store& accounts, const std::string& name,
                                            const std::string& password, const std::string& remote,
                                            int failures_per_minute) {
  guard_.check(name, remote, LoginGuard::Clock::now());
  std::optional<store::User> user;
  // No account has a name outside the rules (store::valid_user_name): no password to check.
  if (store::valid_user_name(name) &&
      !passwords_.run([&] { user = accounts.check_password(name, password); })) {
    // Counted against the address like a failure: a flood whose logins mostly find the lane
    // busy waits then too, and leaves the lane to other addresses.
    guard_.refused(remote, LoginGuard::Clock::now());
    return std::nullopt;
  }
  if (!user) {
    // The wait counts from the answer, not the request: checking a password takes time
    // (argon2, longer on a loaded machine), and the next guess comes after the answer.
    guard_.failed(name, remote, LoginGuard::Clock::now(), failures_per_minute);
    log::warn("login_failed", {{"user", name}, {"remote", remote}});
    fail(401, "bad_credentials", "wrong user name or password");
  }
  guard_.succeeded(name, remote, LoginGuard::Clock::now());
  return user;
}

HttpResponse issue_login(store::Store& accounts, const store::User& user, double lifetime_s) {
  // Said only to whoever knows the password: the name alone does not tell that it is disabled.
  if (user.disabled)
    fail(403, "account_disabled", "this account is disabled: an admin can enable it again");
  const store::IssuedToken t = accounts.issue_token(user, lifetime_s);
  return json_response(200, {{"token", t.token},
                             {"role", std::string(store::to_string(user.role))},
                             {"username", user.name},
                             {"expires_at", t.expires_at}});
}

HttpResponse AuthComponent::logout(Call& c) {
  c.api.store.revoke_token(c.token);
  logged_out_(c.token);  // its WebSocket tickets and WebSockets die with it
  return json_response(200, {{"ok", true}});
}

void AuthComponent::add_routes(Router& router) {
  router.add(
      "POST", {"auth", "login"}, Lane::light, [this](Call& c) { return login(c); }, Access::open);
  router.add("POST", {"auth", "logout"}, Lane::light, [this](Call& c) { return logout(c); });
}

}  // namespace ankle::daemon::routes
