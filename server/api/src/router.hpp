// The REST dispatcher: each component (components.hpp: auth, device, patients, plans,
// sessions, users, audit, WebSocket) registers its endpoints here, once, with the lane the
// server runs them on, so that Api::route and Api::lane read the same table
// (docs/architecture.md).
#pragma once

#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/http/http_values.hpp"

namespace ankle::daemon::routes {

struct Call;
/// A route's handler: a function, or a component's member bound to it (which outlives the
/// router: both belong to the Api).
using Handler = std::function<HttpResponse(Call& call)>;

/// Whether a route needs a bearer token. Open routes are answered before the token is looked
/// at (health, the OpenAPI document, login, the e-stop); a token route without one is 401.
enum class Access { token, open };

/// A method a route answers: "GET", "POST", ... or kAnyMethod, a pattern's answer to every
/// method it has no route of its own for (checks that come before the 405, say).
inline constexpr std::string_view kAnyMethod = "*";

class Router {
 public:
  struct Route {
    std::string method;
    Lane lane = Lane::light;
    Handler handler;
  };
  /// The routes of one path pattern: the segments after /api/v1, "*" standing for any one.
  struct Pattern {
    std::vector<std::string> segments;
    Access access = Access::token;
    std::vector<Route> routes;
    /// The methods a 405 names, in alphabetical order whatever the order of registration
    /// ("GET or PATCH only").
    std::string allowed;
  };
  struct Match {
    const Pattern* pattern = nullptr;  ///< null: no such endpoint
    const Route* route = nullptr;      ///< null with a pattern: 405
  };

  /// Registers `handler` for `method` on `pattern`. Throws std::logic_error when the method
  /// is registered twice on a pattern, or the pattern's routes disagree on `access`.
  void add(std::string_view method, std::initializer_list<std::string_view> pattern, Lane lane,
           Handler handler, Access access = Access::token);

  /// The route for `method` on `segments`: of the patterns that match, the most specific (a
  /// literal beats "*", leftmost first); on it, the method's route, else its kAnyMethod one.
  [[nodiscard]] Match find(std::string_view method, const std::vector<std::string>& segments) const;

 private:
  std::vector<Pattern> patterns_;
};

/// The non-empty segments of a path ("/api//v1/x/" → api, v1, x).
[[nodiscard]] std::vector<std::string> split_path(std::string_view path);

/// The segments after /api/v1 of an API path; nullopt when the path is not under /api/v1.
[[nodiscard]] std::optional<std::vector<std::string>> v1_segments(std::string_view path);

/// Whether the API, not the static files, answers `path`.
[[nodiscard]] bool is_api_path(std::string_view path) noexcept;

}  // namespace ankle::daemon::routes
