// REST /api/v1 and the WebSocket JSON-RPC endpoint (docs/api.md): the dispatcher, in front of
// one component per resource (src/api/*_routes.cpp, registered in src/api/router.hpp), the
// audit log and static files from web/. Works on plain HttpRequest/HttpResponse values; Beast
// stays in http_server.cpp.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ankle/api/api_options.hpp"
#include "ankle/http/http_values.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {
namespace routes {
struct Services;
struct AuditContext;
}  // namespace routes

class Api {
 public:
  Api(DeviceService& device, store::Store& store, ApiOptions options);
  ~Api();
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;

  HttpResponse handle(const HttpRequest& request);
  /// Where the server runs a request (http_server.hpp): the e-stop on the I/O thread, plan
  /// builds and checks, previews, CSV exports and metrics on the heavy pool, the rest on the
  /// light pool: the lane each route registered with (src/api/router.hpp), from the method
  /// and path alone; never blocks.
  [[nodiscard]] static Lane lane(const HttpRequest& request);
  /// On an I/O thread, never waiting (http_server.hpp): GET /device with a token the store
  /// knows from memory, answered from DeviceService::current_device_body; none otherwise (the
  /// request then takes its lane, and the same answer is built there).
  [[nodiscard]] std::optional<HttpResponse> answer_at_once(const HttpRequest& request);
  /// On an I/O thread, never waiting (http_server.hpp): whether the request carries a token
  /// the store knows from memory (its body may then take its time, and its connection keeps
  /// its slot). A valid token not cached, or met while the store is busy, counts as none.
  [[nodiscard]] bool authenticated(const HttpRequest& request);
  std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accept_websocket(
      const HttpRequest& request);
  /// Joined into GET /metrics.
  void set_http_metrics(std::function<std::string()> f);

 private:
  HttpResponse route(const HttpRequest& r, routes::AuditContext& ctx);

  std::unique_ptr<routes::Services> services_;
};

}  // namespace ankle::daemon
