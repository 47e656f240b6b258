// The HTTP/WebSocket server (http_server.hpp): accepting and admitting connections, TLS, the
// I/O threads and the metrics. Beast is compiled in this translation unit only; its parts live
// in src/http/ (sessions, registry, worker pools, message conversion).
#include "ankle/http/http_server.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <cerrno>
#include <cstring>
#include <thread>

#include "ankle/device/log.hpp"
#include "ankle/http/prometheus_text.hpp"
#include "connection_registry.hpp"
#include "http_message.hpp"
#include "http_session.hpp"
#include "worker_pool.hpp"

namespace ankle::daemon {

using namespace httpd;  // NOLINT(google-build-using-namespace): this file is httpd's owner

namespace {

/// Every connection is a descriptor, and so is one closed for room until its strand has
/// closed it. The soft limit (often 1024) is raised towards the hard one when the connection
/// limits need it, with room for the store, DDS and CAN; the log says when it cannot be (the
/// systemd unit sets LimitNOFILE).
void raise_open_file_limit(const ServerOptions& o) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t wanted =
      2 * static_cast<rlim_t>(std::max(0, o.max_connections + o.reserved_connections)) + 256;
  if (limit.rlim_cur >= wanted) return;
  const rlim_t reachable =
      limit.rlim_max == RLIM_INFINITY ? wanted : std::min(wanted, limit.rlim_max);
  limit.rlim_cur = reachable;
  if (setrlimit(RLIMIT_NOFILE, &limit) != 0 || reachable < wanted)
    log::warn("open_file_limit_low", {{"limit", static_cast<std::uint64_t>(reachable)},
                                      {"wanted", static_cast<std::uint64_t>(wanted)}});
}

}  // namespace

struct HttpServer::Impl {
  Impl(const ServerOptions& o, HttpApp a)
      : options(o),
        app(std::move(a)),
        registry(options),
        ioc(o.threads),
        acceptor(ioc),
        retry_accept(ioc),
        light("ankled-light", o.light_workers, o.light_queue, 0),
        heavy("ankled-heavy", o.heavy_workers, o.heavy_queue, 10),
        shared{options, app, registry, counters, light, heavy} {
    if (!options.tls_cert_file.empty() || !options.tls_key_file.empty()) load_tls();
  }

  /// TLS 1.2 or newer only; errors name the file, since a wrong path is the usual cause.
  void load_tls() {
    if (options.tls_cert_file.empty() || options.tls_key_file.empty())
      throw std::runtime_error("TLS needs both a certificate and a key file");
    tls.emplace(net::ssl::context::tls_server);
    tls->set_options(net::ssl::context::default_workarounds | net::ssl::context::no_sslv2 |
                     net::ssl::context::no_sslv3 | net::ssl::context::no_tlsv1 |
                     net::ssl::context::no_tlsv1_1 | net::ssl::context::single_dh_use);
    beast::error_code ec;
    tls->use_certificate_chain_file(options.tls_cert_file, ec);
    if (ec)
      throw std::runtime_error("TLS certificate '" + options.tls_cert_file + "': " + ec.message());
    tls->use_private_key_file(options.tls_key_file, net::ssl::context::pem, ec);
    if (ec) throw std::runtime_error("TLS key '" + options.tls_key_file + "': " + ec.message());
  }

  void listen() {
    beast::error_code ec;
    const auto address = net::ip::make_address(options.host, ec);
    if (ec) throw std::runtime_error("listen address '" + options.host + "': " + ec.message());
    const tcp::endpoint endpoint(address, options.port);
    const std::string where = options.host + ":" + std::to_string(options.port);
    acceptor.open(endpoint.protocol(), ec);
    if (!ec) acceptor.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(endpoint, ec);
    if (!ec) acceptor.listen(net::socket_base::max_listen_connections, ec);
    if (ec) throw std::runtime_error("cannot listen on " + where + ": " + ec.message());
  }
  void do_accept() {
    acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec == net::error::operation_aborted) return;
      if (ec) {
        // Out of descriptors, say: try again shortly instead of spinning on the error.
        fail(ec, "accept");
        retry_accept.expires_after(std::chrono::milliseconds(50));
        retry_accept.async_wait([this](beast::error_code wait_ec) {
          if (!wait_ec) do_accept();
        });
        return;
      }
      admit(std::move(socket));
      do_accept();
    });
  }
  void admit(tcp::socket socket) {
    beast::error_code ec;
    const auto ep = socket.remote_endpoint(ec);
    const std::string address = ec ? std::string("?") : ep.address().to_string();
    Registry::Admission a = registry.admit(address);
    if (a.refused != nullptr) {
      ++counters.refused;
      ++counters.by_class[5];
      // A short 503 written at once on the fresh socket (its buffer is empty), then closed.
      const std::string body = R"({"error":{"code":"too_many_connections","message":")" +
                               std::string(a.refused) + "\"}}";
      const std::string busy =
          "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n"
          "Retry-After: 1\r\nConnection: close\r\nContent-Length: " +
          std::to_string(body.size()) + "\r\n\r\n" + body;
      beast::error_code ignored;
      net::write(socket, net::buffer(busy.data(), busy.size()), ignored);
      socket.shutdown(tcp::socket::shutdown_both, ignored);
      return;
    }
    if (a.evict) a.evict->evict();
    // Small telemetry frames must not wait for the peer's delayed ACK (Nagle: up to 40 ms).
    beast::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    auto slot = std::make_unique<Slot>(registry, a.id);
    if (tls) {
      auto s = std::make_shared<HttpSession<TlsStream>>(shared, std::move(slot), a.reserve, address,
                                                        std::move(socket), *tls);
      registry.attach(a.id, s);
      s->run();
    } else {
      auto s = std::make_shared<HttpSession<beast::tcp_stream>>(shared, std::move(slot), a.reserve,
                                                                address, std::move(socket));
      registry.attach(a.id, s);
      s->run();
    }
  }

  // Declared in the order they may be torn down: sessions (owned by the io_context's
  // handlers and by queued jobs) use the registry, the TLS context and the io_context.
  ServerOptions options;
  HttpApp app;
  Counters counters;
  Registry registry;
  std::optional<net::ssl::context> tls;
  net::io_context ioc;
  tcp::acceptor acceptor;
  net::steady_timer retry_accept;
  WorkerPool light;
  WorkerPool heavy;
  Shared shared;
  std::vector<std::thread> threads;
};

HttpServer::HttpServer(const ServerOptions& options, HttpApp app)
    : impl_(std::make_unique<Impl>(options, std::move(app))) {
  raise_open_file_limit(options);
  impl_->listen();
  impl_->do_accept();
  for (int i = 0; i < std::max(1, options.threads); ++i)
    impl_->threads.emplace_back([this, first = i == 0] {
      (void)pthread_setname_np(pthread_self(), "ankled-io");
      const int nice_value = impl_->options.io_nice;
      if (nice_value != 0 &&
          setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice_value) != 0 && first)
        log::warn("io_priority_not_raised",
                  {{"nice", nice_value}, {"error", std::strerror(errno)}});
      impl_->ioc.run();
    });
}

HttpServer::~HttpServer() {
  stop();
}

void HttpServer::stop() {
  if (!impl_ || impl_->threads.empty()) return;
  impl_->ioc.stop();
  for (auto& t : impl_->threads)
    t.join();
  impl_->threads.clear();
  impl_->light.stop();
  impl_->heavy.stop();
}

bool HttpServer::tls() const {
  return impl_->tls.has_value();
}

std::uint16_t HttpServer::port() const {
  beast::error_code ec;
  const auto ep = impl_->acceptor.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

std::string HttpServer::metrics_text() const {
  const Impl& i = *impl_;
  const auto n = [](const auto& v) { return static_cast<double>(v); };
  std::string out;
  prometheus::family(out, "ankled_http_responses_total", "counter",
                     "HTTP responses by status class.",
                     {{"class=\"1xx\"", n(i.counters.by_class[1].load())},
                      {"class=\"2xx\"", n(i.counters.by_class[2].load())},
                      {"class=\"3xx\"", n(i.counters.by_class[3].load())},
                      {"class=\"4xx\"", n(i.counters.by_class[4].load())},
                      {"class=\"5xx\"", n(i.counters.by_class[5].load())}});
  prometheus::gauge(out, "ankled_http_connections", "Open HTTP and WebSocket connections.",
                    i.registry.open());
  prometheus::counter(out, "ankled_http_connections_refused_total",
                      "Connections refused at the connection or per-address limit, or in a "
                      "reserved slot (503).",
                      n(i.counters.refused.load()));
  prometheus::counter(out, "ankled_http_followups_dropped_total",
                      "Work after an answer (the e-stop's audit entry) dropped because the light "
                      "queue was full.",
                      n(i.counters.followups_dropped.load()));
  prometheus::counter(out, "ankled_http_connections_evicted_total",
                      "Connections closed while waiting for a request header, to make room.",
                      n(i.registry.evicted()));
  prometheus::family(out, "ankled_http_workers_busy", "gauge", "Requests running on a worker pool.",
                     {{"pool=\"light\"", i.light.busy()}, {"pool=\"heavy\"", i.heavy.busy()}});
  prometheus::family(
      out, "ankled_http_queue", "gauge", "Requests waiting for a worker.",
      {{"pool=\"light\"", n(i.light.queued())}, {"pool=\"heavy\"", n(i.heavy.queued())}});
  prometheus::family(
      out, "ankled_http_queue_full_total", "counter",
      "Requests answered 503 because a pool's queue was full.",
      {{"pool=\"light\"", n(i.light.rejected())}, {"pool=\"heavy\"", n(i.heavy.rejected())}});
  return out;
}

}  // namespace ankle::daemon
