// One HTTP connection (private to http_server.cpp): deadlines against slow clients, request
// limits, framing, lanes (I/O thread, light or heavy pool), what a reserved slot serves, the
// connection's phase in the registry (what may be closed to make room) and the upgrade to a
// WebSocket.
#pragma once

#include <algorithm>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "http_message.hpp"
#include "ws_session.hpp"

namespace ankle::daemon::httpd {

/// One HTTP connection over Stream (plain TCP or TLS), on its own strand. One request at a
/// time: the next is read only once this one's response is written.
template <class Stream>
class HttpSession : public Evictable, public std::enable_shared_from_this<HttpSession<Stream>> {
  using std::enable_shared_from_this<HttpSession<Stream>>::shared_from_this;

 public:
  /// `args` are the socket, and for TLS the SSL context after it.
  template <class... Args>
  HttpSession(Shared& shared, std::unique_ptr<Slot> slot, const char* reserve, std::string remote,
              Args&&... args)
      : stream_(std::forward<Args>(args)...),
        shared_(shared),
        slot_(std::move(slot)),
        remote_(std::move(remote)),
        reserve_(reserve),
        header_deadline_(Clock::now() + shared.options.header_timeout) {}

  void run() {
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::start, shared_from_this()));
  }

  void evict() override {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      if (self->slot_) beast::get_lowest_layer(self->stream_).close();
    });
  }

 private:
  const ServerOptions& options() const { return shared_.options; }

  void start() {
    // One deadline from the accept to the first request's last header byte, TLS handshake
    // included: a client cannot hold a slot by sending slowly.
    beast::get_lowest_layer(stream_).expires_at(header_deadline_);
    if constexpr (kIsTls<Stream>) {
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
    parser_->body_limit(options().body_limit_bytes);
    parser_->header_limit(16 * 1024);
    if (first_) {
      beast::get_lowest_layer(stream_).expires_at(header_deadline_);
      if (!heard_) {
        // The first bytes alone, to tell the registry that this client has begun to talk
        // (Phase::partial_header); a whole header in them is parsed at once from the buffer.
        stream_.async_read_some(
            buffer_.prepare(kFirstRead),
            beast::bind_front_handler(&HttpSession::on_first_bytes, shared_from_this()));
        return;
      }
    } else {
      slot_->registry().set_phase(slot_->id(), Phase::idle);
      beast::get_lowest_layer(stream_).expires_after(options().idle_timeout);
    }
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }
  void on_first_bytes(beast::error_code ec, std::size_t n) {
    if (ec) return on_error(ec);
    buffer_.commit(n);
    heard_ = true;
    slot_->registry().set_phase(slot_->id(), Phase::partial_header);
    do_read();
  }
  void on_header(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    first_ = false;
    const auto& h = parser_->get();
    version_ = h.version();
    if (h.target().size() > options().target_limit_bytes)
      return reply(error_response(414, "uri_too_long", "the request target is too long"), false);
    // RFC 9112 §3.2: exactly one Host in HTTP/1.1, at most one before.
    const auto hosts = h.equal_range(http::field::host);
    const auto host_count = std::distance(hosts.first, hosts.second);
    if (host_count > 1 || (host_count == 0 && version_ >= 11))
      return reply(error_response(400, "bad_host", "a request needs exactly one Host header"),
                   false);
    if (!transfer_encoding_ok(h))
      return reply(error_response(400, "bad_request",
                                  "Transfer-Encoding other than a single, final chunked"),
                   false);
    head_ = to_request(h, remote_);
    if (!head_) return reply(error_response(400, "bad_request", "malformed request target"), false);
    lane_ = shared_.app.lane ? shared_.app.lane(*head_) : Lane::light;
    Registry& registry = slot_->registry();
    // A reserved slot serves the e-stop and the health check only (docs/security.md): what no
    // other client can fill. Anything else moves to a general slot if one has come free.
    if (reserve_ != nullptr && registry.promote(slot_->id())) reserve_ = nullptr;
    if (reserve_ != nullptr && !vital(*head_)) {
      ++shared_.counters.refused;
      return reply(reserve_only_response(reserve_), false);
    }
    // A body from a client not known at once (no token, or one not in the token cache) has
    // a short deadline and a small pool, and may be closed for room; a known client's has
    // the usual deadline and keeps its slot, as does the e-stop once it is read.
    trusted_ = shared_.app.authenticated && shared_.app.authenticated(*head_);
    const bool body = parser_->chunked() || parser_->content_length().value_or(0) > 0;
    if (body && !trusted_) {
      if (const std::shared_ptr<Evictable> oldest = registry.open_body(slot_->id()))
        oldest->evict();
      beast::get_lowest_layer(stream_).expires_after(options().open_body_timeout);
    } else {
      registry.set_phase(slot_->id(), in_progress_phase());
      beast::get_lowest_layer(stream_).expires_after(options().request_timeout);
    }
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }
  /// What a reserved slot serves besides the e-stop: GET and HEAD of `reserve_paths`.
  [[nodiscard]] bool vital(const HttpRequest& r) const {
    if (lane_ == Lane::io) return true;
    if (r.method != "GET" && r.method != "HEAD") return false;
    const auto& paths = options().reserve_paths;
    return std::find(paths.begin(), paths.end(), r.path) != paths.end();
  }
  [[nodiscard]] Phase in_progress_phase() const {
    return trusted_ || lane_ == Lane::io ? Phase::trusted : Phase::in_progress;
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
    auto req = std::make_shared<http::request<http::string_body>>(parser_->release());
    keep_alive_ = req->keep_alive();
    slot_->registry().set_phase(slot_->id(), in_progress_phase());
    std::optional<HttpRequest> request = std::move(head_);
    head_.reset();
    request->body = std::move(req->body());
    if (websocket::is_upgrade(*req)) return upgrade(req, std::move(*request));
    // The hop to a worker and back is two thread wake-ups: what is at hand is answered here.
    if (shared_.app.answer_at_once)
      if (std::optional<HttpResponse> res = shared_.app.answer_at_once(*request))
        return reply(*res, keep_alive_);
    if (lane_ == Lane::io) {
      HttpResponse res = handle(*request);
      if (res.after && !shared_.light.try_post(std::move(res.after))) {
        ++shared_.counters.followups_dropped;
        log::warn("followup_dropped", {{"method", request->method}, {"path", request->path}});
      }
      return reply(res, keep_alive_);
    }
    WorkerPool& pool = lane_ == Lane::heavy ? shared_.heavy : shared_.light;
    const bool queued = pool.try_post([self = shared_from_this(), request = std::move(*request)] {
      HttpResponse res = self->handle(request);
      std::function<void()> after = std::move(res.after);
      net::post(self->stream_.get_executor(),
                [self, res = std::move(res)] { self->reply(res, self->keep_alive_); });
      if (after) after();
    });
    if (!queued) reply(busy_response(), keep_alive_);
  }
  HttpResponse handle(const HttpRequest& request) {
    try {
      return shared_.app.handle(request);
    } catch (const std::exception& e) {
      log::error("http_handler_failed",
                 {{"method", request.method}, {"path", request.path}, {"error", e.what()}});
    } catch (...) {
      log::error("http_handler_failed", {{"method", request.method}, {"path", request.path}});
    }
    return error_response(500, "internal", "internal error");
  }
  void upgrade(const std::shared_ptr<http::request<http::string_body>>& req, HttpRequest request) {
    const bool queued = shared_.light.try_post(
        [self = shared_from_this(), req, request = std::move(request)]() mutable {
          std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>> accepted;
          try {
            if (self->shared_.app.ws_accept) accepted = self->shared_.app.ws_accept(request);
          } catch (const std::exception& e) {
            log::error("websocket_accept_failed", {{"path", request.path}, {"error", e.what()}});
            accepted.first = error_response(500, "internal", "internal error");
          }
          net::post(self->stream_.get_executor(),
                    [self, req, accepted = std::move(accepted)]() mutable {
                      self->finish_upgrade(*req, accepted);
                    });
        });
    if (!queued) reply(busy_response(), false);
  }
  void finish_upgrade(
      const http::request<http::string_body>& req,
      const std::pair<std::optional<HttpResponse>, std::shared_ptr<WsHandler>>& accepted) {
    const auto& [refusal, handler] = accepted;
    if (refusal || !handler)
      return reply(refusal ? *refusal : error_response(404, "not_found", "no such endpoint"),
                   false);
    slot_->registry().set_phase(slot_->id(), Phase::websocket);
    std::make_shared<WsSession<Stream>>(std::move(stream_), handler, shared_, std::move(slot_))
        ->run(req);
  }
  void reply(const HttpResponse& r, bool keep_alive) {
    // A reserved slot is given back after each answer: the next e-stop may need it.
    keep_alive = keep_alive && reserve_ == nullptr;
    const unsigned cls = r.status / 100;
    if (cls >= 1 && cls <= 5) ++shared_.counters.by_class[cls];
    response_ =
        std::make_shared<http::response<http::string_body>>(to_beast(r, version_, keep_alive));
    // A client that does not read its answer does not keep the slot either.
    beast::get_lowest_layer(stream_).expires_after(options().request_timeout);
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

  static constexpr std::size_t kFirstRead = 4096;

  Stream stream_;
  beast::flat_buffer buffer_;
  Shared& shared_;
  std::unique_ptr<Slot> slot_;  ///< handed to the WebSocket on an upgrade
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::optional<HttpRequest> head_;  ///< the request being read, from its header
  std::string remote_;
  const char* reserve_;  ///< in a reserved slot: why (Registry::Admission::reserve)
  Clock::time_point header_deadline_;
  Lane lane_ = Lane::light;  ///< of the request being read
  bool trusted_ = false;     ///< the request being read has a token known at once
  unsigned version_ = 11;
  bool keep_alive_ = false;
  bool first_ = true;
  bool heard_ = false;  ///< the first bytes have come
};

}  // namespace ankle::daemon::httpd
