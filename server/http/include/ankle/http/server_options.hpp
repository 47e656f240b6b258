// The HTTP server's settings (http_server.hpp): the listening address, the size limits and
// deadlines, the connection limits and their reserve, the threads and worker pools, TLS.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ankle::daemon {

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

}  // namespace ankle::daemon
