// POST /users: accounts, created by an admin (docs/security.md).
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

HttpResponse add_user(Call& c) {
  c.need(Role::admin);
  const json body = ankle::json::parse_body(c.request.body);
  const std::string name = ankle::json::text(body, "username", 64, true);
  const auto role = store::role_from_string(ankle::json::text(body, "role", 16, true));
  if (!role) fail(422, "out_of_range", "role must be therapist, observer or admin", "role");
  const std::string password = ankle::json::text(body, "password", 1024, true);
  if (password.size() < 8)
    fail(422, "out_of_range", "password needs at least 8 characters", "password");
  if (!store::valid_user_name(name))
    fail(422, "out_of_range", "username must be 1-64 letters, digits, '_', '-', '.' or '@'",
         "username");
  c.audit.detail = "user " + name + " as " + std::string(store::to_string(*role));
  const store::User u = c.api.store.add_user(name, *role, password);
  return json_response(
      201, {{"id", u.id}, {"username", u.name}, {"role", std::string(store::to_string(u.role))}});
}

/// Only an admin learns that the method is wrong.
HttpResponse other_method(Call& c) {
  c.need(Role::admin);
  c.wrong_method();
}

}  // namespace

void add_user_routes(Router& router) {
  router.add("POST", {"users"}, Lane::light, add_user);
  router.add(kAnyMethod, {"users"}, Lane::light, other_method);
}

}  // namespace ankle::daemon::routes
