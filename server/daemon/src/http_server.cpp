#include "ankle/daemon/http_server.hpp"

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <iostream>
#include <thread>
#include <type_traits>

namespace ankle::daemon {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

struct Counters {
  std::atomic<std::uint64_t> by_class[6]{};  // 1xx..5xx; [0] unused
  std::atomic<int> connections{0};
  std::atomic<std::uint64_t> refused{0};
};

void fail(beast::error_code ec, const char* what) {
  // Client-side ends are routine; log only what an operator could act on.
  if (ec == net::error::operation_aborted || ec == websocket::error::closed ||
      ec == beast::error::timeout || ec == net::error::eof || ec == net::error::connection_reset ||
      ec == http::error::end_of_stream || ec == net::ssl::error::stream_truncated)
    return;
  std::cerr << "ankled: http: " << what << ": " << ec.message() << '\n';
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/// Percent-decoding; nothing when malformed (the request is then a 400).
std::optional<std::string> url_decode(std::string_view s, bool plus_is_space) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%') {
      if (i + 2 >= s.size()) return std::nullopt;
      const int hi = hex_value(s[i + 1]), lo = hex_value(s[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (plus_is_space && s[i] == '+') {
      out.push_back(' ');
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

std::optional<HttpRequest> to_request(const http::request<http::string_body>& req,
                                      const std::string& remote) {
  HttpRequest r;
  r.method = std::string(req.method_string());
  const std::string_view target(req.target().data(), req.target().size());
  const auto q = target.find('?');
  const auto path = url_decode(target.substr(0, q), false);
  if (!path) return std::nullopt;
  r.path = *path;
  if (q != std::string_view::npos) {
    std::string_view rest = target.substr(q + 1);
    while (!rest.empty()) {
      const auto amp = rest.find('&');
      const std::string_view pair = rest.substr(0, amp);
      const auto eq = pair.find('=');
      const auto key = url_decode(pair.substr(0, eq), true);
      const auto value =
          url_decode(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1), true);
      if (!key || !value) return std::nullopt;
      if (!key->empty()) r.query[*key] = *value;
      if (amp == std::string_view::npos) break;
      rest = rest.substr(amp + 1);
    }
  }
  r.authorization = std::string(req[http::field::authorization]);
  r.origin = std::string(req[http::field::origin]);
  r.host = std::string(req[http::field::host]);
  r.body = req.body();
  r.remote = remote;
  return r;
}

http::response<http::string_body> to_beast(const HttpResponse& r, unsigned version,
                                           bool keep_alive) {
  http::response<http::string_body> res{static_cast<http::status>(r.status), version};
  res.set(http::field::server, "ankled");
  res.set(http::field::content_type, r.content_type);
  res.set(http::field::cache_control, "no-store");
  res.set("X-Content-Type-Options", "nosniff");
  for (const auto& [k, v] : r.headers)
    res.set(k, v);
  res.keep_alive(keep_alive);
  res.body() = r.body;
  res.prepare_payload();
  return res;
}

HttpResponse error_response(unsigned status, const char* code, const char* message) {
  return {status,
          "application/json",
          std::string(R"({"error":{"code":")") + code + R"(","message":")" + message + "\"}}",
          {}};
}

/// One WebSocket connection over Stream (plain TCP or TLS), on its own strand.
template <class Stream>
class WsSession : public WsConnection, public std::enable_shared_from_this<WsSession<Stream>> {
  using std::enable_shared_from_this<WsSession<Stream>>::shared_from_this;

 public:
  WsSession(Stream&& stream, std::shared_ptr<WsHandler> handler, Counters& counters)
      : ws_(std::move(stream)), handler_(std::move(handler)), counters_(counters) {}
  ~WsSession() override { --counters_.connections; }

  void run(const http::request<http::string_body>& req) {
    // The WebSocket's own timeouts take over from the HTTP ones.
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(std::size_t{64} * 1024);
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  void send(std::string text, bool droppable) override {
    net::post(ws_.get_executor(),
              [self = shared_from_this(), text = std::move(text), droppable]() mutable {
                if (self->closed_) return;
                // A slow client loses telemetry, never session or safety messages.
                if (self->queue_.size() >= kMaxQueue) {
                  if (droppable) return;
                  for (auto it = self->queue_.begin(); it != self->queue_.end(); ++it)
                    if (it->second && it != self->queue_.begin()) {
                      self->queue_.erase(it);
                      break;
                    }
                }
                self->queue_.emplace_back(std::move(text), droppable);
                if (self->queue_.size() == 1) self->write_next();
              });
  }

  void close() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      if (self->closed_) return;
      self->closed_ = true;
      self->ws_.async_close(websocket::close_code::normal, [self](beast::error_code) {});
    });
  }

 private:
  static constexpr std::size_t kMaxQueue = 256;

  void on_accept(beast::error_code ec) {
    if (ec) return fail(ec, "websocket accept");
    handler_->on_open(shared_from_this());
    do_read();
  }
  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      closed_ = true;
      handler_->on_close(shared_from_this());
      return fail(ec, "websocket read");
    }
    const std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    handler_->on_message(shared_from_this(), text);
    do_read();
  }
  void write_next() {
    ws_.text(true);
    ws_.async_write(net::buffer(queue_.front().first),
                    beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }
  void on_write(beast::error_code ec, std::size_t) {
    if (ec) {
      closed_ = true;
      return fail(ec, "websocket write");
    }
    queue_.pop_front();
    if (!queue_.empty() && !closed_) write_next();
  }

  websocket::stream<Stream> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<WsHandler> handler_;
  Counters& counters_;
  std::deque<std::pair<std::string, bool>> queue_;
  bool closed_ = false;
};

/// One HTTP connection over Stream (plain TCP or TLS), on its own strand.
template <class Stream>
class HttpSession : public std::enable_shared_from_this<HttpSession<Stream>> {
  using std::enable_shared_from_this<HttpSession<Stream>>::shared_from_this;

 public:
  /// `args` are the socket, and for TLS the SSL context after it.
  template <class... Args>
  HttpSession(const ServerOptions& options, const HttpServer::Handler& handler,
              const HttpServer::WsAccept& ws_accept, Counters& counters, Args&&... args)
      : stream_(std::forward<Args>(args)...),
        options_(options),
        handler_(handler),
        ws_accept_(ws_accept),
        counters_(counters) {
    beast::error_code ec;
    const auto ep = beast::get_lowest_layer(stream_).socket().remote_endpoint(ec);
    remote_ = ec ? std::string("?") : ep.address().to_string();
  }
  ~HttpSession() {
    if (!upgraded_) --counters_.connections;
  }

  void run() {
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::start, shared_from_this()));
  }

 private:
  void start() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(options_.header_timeout);
      stream_.async_handshake(
          net::ssl::stream_base::server,
          beast::bind_front_handler(&HttpSession::on_handshake, shared_from_this()));
    } else {
      do_read();
    }
  }
  void on_handshake(beast::error_code ec) {
    if (ec) return fail(ec, "tls handshake");
    do_read();
  }
  void do_read() {
    parser_.emplace();
    parser_->body_limit(options_.body_limit_bytes);
    parser_->header_limit(16 * 1024);
    beast::get_lowest_layer(stream_).expires_after(first_ ? options_.header_timeout
                                                          : options_.idle_timeout);
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }
  void on_header(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    first_ = false;
    beast::get_lowest_layer(stream_).expires_after(options_.request_timeout);
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }
  void on_error(beast::error_code ec) {
    if (ec == http::error::body_limit) {
      return reply(error_response(413, "payload_too_large", "the request body is too large"),
                   false);
    }
    if (ec == http::error::header_limit) {
      return reply(error_response(431, "headers_too_large", "the request headers are too large"),
                   false);
    }
    if (ec == http::error::end_of_stream || ec == beast::error::timeout) return do_close();
    if (ec.category() == beast::error_code(http::error::bad_target).category()) {
      // Any other parse error of the HTTP grammar.
      return reply(error_response(400, "bad_request", "malformed HTTP request"), false);
    }
    return fail(ec, "read");
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    http::request<http::string_body> req = parser_->release();
    const auto request = to_request(req, remote_);
    if (!request)
      return reply(error_response(400, "bad_request", "malformed request target"), false);
    if (websocket::is_upgrade(req)) {
      auto [refusal, handler] = ws_accept_(*request);
      if (refusal || !handler)
        return reply(refusal ? *refusal : error_response(404, "not_found", "no such endpoint"),
                     false);
      upgraded_ = true;  // the connection now counts as the WebSocket's
      std::make_shared<WsSession<Stream>>(std::move(stream_), std::move(handler), counters_)
          ->run(req);
      return;
    }
    HttpResponse res;
    try {
      res = handler_(*request);
    } catch (const std::exception& e) {
      std::cerr << "ankled: http: handler for " << request->method << ' ' << request->path
                << " failed: " << e.what() << '\n';
      res = error_response(500, "internal", "internal error");
    }
    version_ = req.version();
    reply(res, req.keep_alive());
  }
  void reply(const HttpResponse& r, bool keep_alive) {
    const unsigned cls = r.status / 100;
    if (cls >= 1 && cls <= 5) ++counters_.by_class[cls];
    response_ =
        std::make_shared<http::response<http::string_body>>(to_beast(r, version_, keep_alive));
    http::async_write(stream_, *response_,
                      beast::bind_front_handler(&HttpSession::on_write, shared_from_this(),
                                                response_->keep_alive()));
  }
  void on_write(bool keep_alive, beast::error_code ec, std::size_t) {
    if (ec) return fail(ec, "write");
    response_.reset();
    if (!keep_alive) return do_close();
    do_read();
  }
  void do_close() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(5));
      stream_.async_shutdown([self = shared_from_this()](beast::error_code) {});
    } else {
      beast::error_code ec;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    }
  }

  Stream stream_;
  beast::flat_buffer buffer_;
  const ServerOptions& options_;
  const HttpServer::Handler& handler_;
  const HttpServer::WsAccept& ws_accept_;
  Counters& counters_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::string remote_;
  unsigned version_ = 11;
  bool first_ = true;
  bool upgraded_ = false;
};

}  // namespace

struct HttpServer::Impl {
  Impl(const ServerOptions& o, Handler h, WsAccept w)
      : options(o), handler(std::move(h)), ws_accept(std::move(w)), ioc(o.threads), acceptor(ioc) {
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
      if (ec) {
        if (ec == net::error::operation_aborted) return;
        fail(ec, "accept");
      } else if (counters.connections.load() >= options.max_connections) {
        ++counters.refused;
        ++counters.by_class[5];
        // Too many: a short 503 written synchronously on the fresh socket, then closed.
        const std::string body =
            R"({"error":{"code":"too_many_connections","message":"connection limit reached"}})";
        const std::string busy =
            "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n"
            "Connection: close\r\nContent-Length: " +
            std::to_string(body.size()) + "\r\n\r\n" + body;
        beast::error_code ignored;
        net::write(socket, net::buffer(busy.data(), busy.size()), ignored);
        socket.shutdown(tcp::socket::shutdown_both, ignored);
      } else {
        ++counters.connections;
        // Small telemetry frames must not wait for the peer's delayed ACK (Nagle: up to 40 ms).
        beast::error_code ignored;
        socket.set_option(tcp::no_delay(true), ignored);
        if (tls)
          std::make_shared<HttpSession<TlsStream>>(options, handler, ws_accept, counters,
                                                   std::move(socket), *tls)
              ->run();
        else
          std::make_shared<HttpSession<beast::tcp_stream>>(options, handler, ws_accept, counters,
                                                           std::move(socket))
              ->run();
      }
      do_accept();
    });
  }

  ServerOptions options;
  Handler handler;
  WsAccept ws_accept;
  net::io_context ioc;
  tcp::acceptor acceptor;
  std::optional<net::ssl::context> tls;
  Counters counters;
  std::vector<std::thread> threads;
};

HttpServer::HttpServer(const ServerOptions& options, Handler handler, WsAccept ws_accept)
    : impl_(std::make_unique<Impl>(options, std::move(handler), std::move(ws_accept))) {
  impl_->listen();
  impl_->do_accept();
  for (int i = 0; i < std::max(1, options.threads); ++i)
    impl_->threads.emplace_back([this] { impl_->ioc.run(); });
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
  std::string out =
      "# HELP ankled_http_responses_total HTTP responses by status class.\n"
      "# TYPE ankled_http_responses_total counter\n";
  for (int c = 1; c <= 5; ++c)
    out += "ankled_http_responses_total{class=\"" + std::to_string(c) + "xx\"} " +
           std::to_string(impl_->counters.by_class[c].load()) + "\n";
  out +=
      "# HELP ankled_http_connections Open HTTP and WebSocket connections.\n"
      "# TYPE ankled_http_connections gauge\nankled_http_connections " +
      std::to_string(impl_->counters.connections.load()) + "\n";
  out +=
      "# HELP ankled_http_connections_refused_total Connections refused at the limit (503).\n"
      "# TYPE ankled_http_connections_refused_total "
      "counter\nankled_http_connections_refused_total " +
      std::to_string(impl_->counters.refused.load()) + "\n";
  return out;
}

}  // namespace ankle::daemon
