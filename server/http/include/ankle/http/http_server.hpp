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
// Requests and WebSocket messages are handed to the application as plain values
// (http_values.hpp): no Beast types leave http_server.cpp.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "ankle/http/http_values.hpp"
#include "ankle/http/server_options.hpp"

namespace ankle::daemon {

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
