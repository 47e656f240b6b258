// HTTP/1.1 and WebSocket on one port (Boost.Beast, SPEC §7), after Beast's async server
// examples: a strand per connection, optional TLS (OpenSSL), timeouts on every read, a body limit
// (413), a header limit, a connection limit (503), keep-alive. Requests and WebSocket messages are
// handed to the API as plain values (no Beast types leave this file's implementation), so the API
// and its tests do not compile Beast.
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
  std::string remote;  ///< peer address, for rate limits
};

struct HttpResponse {
  unsigned status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

/// A WebSocket connection as the API sees it. send() is thread-safe and never blocks: it
/// queues (a slow client's oldest droppable messages go first when the queue is full).
class WsConnection {
 public:
  virtual ~WsConnection() = default;
  virtual void send(std::string text, bool droppable) = 0;
  virtual void close() = 0;
};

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
  std::chrono::seconds header_timeout{10};
  std::chrono::seconds request_timeout{30};
  std::chrono::seconds idle_timeout{60};
  int max_connections = 128;
  int threads = 2;
  /// Both set: HTTPS and WSS only (TLS 1.2+), from PEM files; both empty: plain HTTP.
  std::string tls_cert_file, tls_key_file;
};

class HttpServer {
 public:
  using Handler = std::function<HttpResponse(const HttpRequest&)>;
  /// For an upgrade request: a refusal (sent as HTTP), or the handler for the new connection.
  using WsAccept = std::function<std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>>(
      const HttpRequest&)>;

  /// Binds (throws std::runtime_error naming the address when it cannot) and starts serving.
  HttpServer(const ServerOptions& options, Handler handler, WsAccept ws_accept);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  [[nodiscard]] std::uint16_t port() const;
  [[nodiscard]] bool tls() const;
  /// Requests served, by status class, for the metrics.
  [[nodiscard]] std::string metrics_text() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ankle::daemon
