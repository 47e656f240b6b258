// HTTP/1.1 and WebSocket on one port (Boost.Beast, docs/api.md), after Beast's async server
// examples: a strand per connection, optional TLS (OpenSSL), keep-alive, a body limit (413), a
// header limit (431), a target limit (414), exactly one Host (400).
//
// The I/O threads only read, parse and write: they must always be free for an emergency stop
// (docs/security.md). The application sorts each request into a lane: the e-stop runs on the
// I/O thread at once; everything else runs on one of two worker pools with bounded queues (503
// with Retry-After when full): a light pool for store reads and writes, and a heavy pool, at a
// lower CPU priority, for plan builds, previews, CSV and metrics. WebSocket messages go to the
// light pool too, one at a time per connection.
//
// Connections: a general limit and a per-address limit, at either of which a new connection
// closes one that is not known to be trusted (the longest header-less one first: slowloris); a
// small reserve beyond them that serves only the e-stop and the health check; a total header
// deadline, an idle deadline, and for a body without a known token a short deadline and a
// small pool of its own. So nothing other clients do keeps the e-stop out (docs/security.md).
// Requests and WebSocket messages are handed to the application as plain values: no Beast
// types leave http_server.cpp.
#pragma once

#include <chrono>
#include <cstdint>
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

struct ServerOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;  ///< 0: any free port (see HttpServer::port())
  std::size_t body_limit_bytes = 1 << 20;
  std::size_t target_limit_bytes = 4096;  ///< longer request targets: 414
  /// From the connection's accept to its first request's last header byte (slowloris).
  std::chrono::seconds header_timeout{5};
  /// For a request's body, and for writing its response.
  std::chrono::seconds request_timeout{30};
  /// For the body of a request whose token is not known at once (a login, or anything from
  /// a stranger), from its last header byte: such a body is a few hundred bytes.
  std::chrono::seconds open_body_timeout{5};
  /// Such bodies read at the same time; beyond, the one read longest is closed.
  int max_open_bodies = 16;
  /// Between requests on a keep-alive connection, up to the next request's last header byte.
  std::chrono::seconds idle_timeout{30};
  int max_connections = 128;
  /// Beyond max_connections and the per-address limit, when no connection there may be closed
  /// for room: they serve only the e-stop and `reserve_paths`; anything else is a 503.
  int reserved_connections = 16;
  int max_connections_per_address = 32;
  /// Besides the e-stop, what a reserved slot serves (GET and HEAD): the health check, so a
  /// monitor still sees the daemon alive when every slot is taken.
  std::vector<std::string> reserve_paths{"/api/v1/health"};
  int threads = 1;  ///< I/O threads (`[server] io_threads`)
  /// The I/O threads' nice value: above every other thread of the machine but the control
  /// loop, so that the e-stop is read at once on a busy machine (needs CAP_SYS_NICE, which
  /// the systemd unit grants; without it they run at 0 and the start-up log says so).
  int io_nice = -10;
  int light_workers = 2;
  std::size_t light_queue = 64;  ///< waiting requests beyond the running ones
  int heavy_workers = 2;
  std::size_t heavy_queue = 4;
  /// Both set: HTTPS and WSS only (TLS 1.2+), from PEM files; both empty: plain HTTP.
  std::string tls_cert_file, tls_key_file;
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

class HttpServer {
 public:
  /// Binds (throws std::runtime_error naming the address when it cannot) and starts serving.
  HttpServer(const ServerOptions& options, HttpApp app);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  [[nodiscard]] std::uint16_t port() const;
  [[nodiscard]] bool tls() const;
  /// Requests served by status class, connections, refusals and the worker pools, for the
  /// metrics.
  [[nodiscard]] std::string metrics_text() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ankle::daemon
