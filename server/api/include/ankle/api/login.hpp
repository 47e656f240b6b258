// The login's rules (docs/security.md, "Accounts"): the back-off of failed logins, the lane the
// password checks run on, and the login itself on them (LoginDesk). One owner for the tablet's
// POST /auth/login (auth_routes.cpp) and the records host's clinic view (server/clinic), so that
// both hosts hold a guesser off the same way.
#pragma once

#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "ankle/http/http_values.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon::routes {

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

/// A login checked under the rules above, for any host that keeps its accounts in a store.
class LoginDesk {
 public:
  /// The account `name` whose password this is. Throws ApiError 429 while the back-off holds
  /// and 401 for a wrong name or password (logged, counted); nullopt, counted against the
  /// address, while the lane checks another (answer login_busy()). A disabled account is
  /// returned: issue_login says so, only to whoever knows its password.
  std::optional<store::User> check(store::Store& accounts, const std::string& name,
                                   const std::string& password, const std::string& remote,
                                   int failures_per_minute);

 private:
  LoginGuard guard_;
  PasswordLane passwords_;
};

/// The answer while another password is being checked: 503 with Retry-After, no worker waits.
HttpResponse login_busy();
/// A checked account's token: 200 {"token","role","username","expires_at"}; 403 (thrown) for a
/// disabled account.
HttpResponse issue_login(store::Store& accounts, const store::User& user, double lifetime_s);
/// The JSON error body of `e` with its status.
HttpResponse error_response(const ankle::json::ApiError& e);
/// The token of an `Authorization: Bearer` header; empty without one.
std::string bearer_token(const HttpRequest& r);

}  // namespace ankle::daemon::routes
