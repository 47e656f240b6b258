// What the HTTP server and the application exchange (http_server.hpp serves them): requests
// and responses as plain values, the lane a request runs on, a WebSocket connection and its
// handler, and HttpApp, the functions the application gives the server. No Beast type here:
// the API (server/api) is written against these alone.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ankle::daemon {

struct HttpRequest {
  std::string method;  ///< "GET", "POST", ...
  std::string path;    ///< decoded path without the query
  std::map<std::string, std::string> query;
  std::string authorization, origin, host;
  std::string idempotency_key;  ///< the Idempotency-Key header (POST /sessions), empty without one
  std::string body;
  std::string remote;  ///< peer address, for rate limits and the log
};

struct HttpResponse {
  unsigned status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  /// Work that follows the answer and may wait for a lock (the e-stop's audit entry): run on
  /// a light worker once the answer is on its way; dropped and counted when the light
  /// queue is full.
  std::function<void()> after = {};
};

/// Where a request is handled; the application decides from the method and path alone.
enum class Lane {
  io,     ///< on the I/O thread, at once: only what never blocks nor waits for a lock (e-stop)
  light,  ///< the light worker pool: store reads and writes, device commands, static files
  heavy,  ///< the heavy worker pool: plan builds and checks, previews, CSV exports, metrics
};

/// A WebSocket connection as the API sees it. send() is thread-safe and never blocks: it
/// queues (a slow client's oldest droppable messages go first when the queue is full).
class WsConnection {
 public:
  virtual ~WsConnection() = default;
  virtual void send(std::string text, bool droppable) = 0;
  virtual void close() = 0;
};

/// Called on a light worker, one call at a time per connection, in order.
class WsHandler {
 public:
  virtual ~WsHandler() = default;
  virtual void on_open(const std::shared_ptr<WsConnection>& connection) = 0;
  virtual void on_message(const std::shared_ptr<WsConnection>& connection,
                          const std::string& text) = 0;
  virtual void on_close(const std::shared_ptr<WsConnection>& connection) = 0;
};

/// What the server asks of the application.
struct HttpApp {
  std::function<HttpResponse(const HttpRequest&)> handle;
  /// Called on an I/O thread: must not block. Empty: every request is light.
  std::function<Lane(const HttpRequest&)> lane;
  /// Called on an I/O thread before `lane`: the answer when the application has it at hand
  /// without waiting for anything (GET /device from memory), else none and the request takes
  /// its lane. Must not block. Empty: none.
  std::function<std::optional<HttpResponse>(const HttpRequest&)> answer_at_once;
  /// Whether a request's token is known at once, from its header alone (called on an I/O
  /// thread: must not block). Its body then has `request_timeout`, and its connection is not
  /// closed for room while the request is in progress. Empty: none is.
  std::function<bool(const HttpRequest&)> authenticated;
  /// For an upgrade request (on a light worker): a refusal (sent as HTTP), or the handler for
  /// the new connection.
  std::function<std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>>(
      const HttpRequest&)>
      ws_accept;
};

}  // namespace ankle::daemon
