// One WebSocket connection (private to http_server.cpp): its reads, and a send queue bounded
// in messages and bytes in which telemetry is dropped before session or safety messages.
#pragma once

#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <deque>
#include <memory>
#include <string>
#include <utility>

#include "http_message.hpp"

namespace ankle::daemon::httpd {

/// One WebSocket connection over Stream (plain TCP or TLS), on its own strand. The handler
/// runs on the light pool, one call at a time: the next message is read only when the
/// handler is done with this one. What waits to be sent is bounded (enqueue).
template <class Stream>
class WsSession : public WsConnection, public std::enable_shared_from_this<WsSession<Stream>> {
  using std::enable_shared_from_this<WsSession<Stream>>::shared_from_this;

 public:
  WsSession(Stream&& stream, std::shared_ptr<WsHandler> handler, Shared& shared,
            std::unique_ptr<Slot> slot)
      : ws_(std::move(stream)),
        handler_(std::move(handler)),
        shared_(shared),
        slot_(std::move(slot)) {}

  void run(const http::request<http::string_body>& req) {
    // The WebSocket's own timeouts take over from the HTTP ones.
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(std::size_t{64} * 1024);
    // The kernel's share of what waits for this client, fixed instead of autotuned (up to 4 MB
    // on loopback): telemetry needs under 100 KB/s, and a client that does not read fills it
    // within seconds, so that the send queue's bound (enqueue) finds it.
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(kSendBufferBytes), ec);
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  void send(std::string text, bool droppable) override {
    net::post(ws_.get_executor(),
              [self = shared_from_this(), text = std::move(text), droppable]() mutable {
                self->enqueue(std::move(text), droppable);
              });
  }

  void close() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      if (self->closed_) return;
      self->closed_ = true;
      // The closing handshake waits for the write in flight: a client that does not read would
      // hold it, and its slot, for ever.
      self->close_deadline_.expires_after(kCloseTimeout);
      self->close_deadline_.async_wait([self](beast::error_code ec) {
        if (ec) return;  // closed in time
        beast::error_code ignored;
        beast::get_lowest_layer(self->ws_).socket().close(ignored);
      });
      self->ws_.async_close(websocket::close_code::normal,
                            [self](beast::error_code) { self->close_deadline_.cancel(); });
    });
  }

 private:
  /// What may wait for one client, in messages and in bytes: a client that reads keeps its
  /// queue near empty (telemetry is a few hundred bytes at most 100 times a second).
  static constexpr std::size_t kMaxQueue = 256;
  static constexpr std::size_t kMaxQueueBytes = std::size_t{1} << 20;
  static constexpr int kSendBufferBytes = 64 * 1024;       ///< SO_SNDBUF (the kernel doubles it)
  static constexpr std::chrono::seconds kCloseTimeout{5};  ///< for close()'s handshake

  /// Whether a message of `more` bytes may join the queue (one alone always may: the hub's
  /// messages are small, a request's `id` bounded).
  [[nodiscard]] bool fits(std::size_t more) const {
    return queue_.empty() || (queue_.size() < kMaxQueue && queued_bytes_ + more <= kMaxQueueBytes);
  }
  /// On the strand. A slow client loses telemetry, never session or safety messages: when a
  /// message that may not be dropped finds no room even after the waiting telemetry is gone,
  /// the client is not reading, and it is closed (it reconnects and gets a fresh snapshot).
  /// Without that, its queue grew with every request it sent (the probe's 60 KB ping ids:
  /// 300 MB in seconds).
  void enqueue(std::string text, bool droppable) {
    if (closed_) return;
    const std::size_t size = text.size();
    if (!fits(size)) {
      if (droppable) return;
      // The front is being written: it stays.
      for (auto it = queue_.begin() + 1; it != queue_.end() && !fits(size);) {
        if (it->second) {
          queued_bytes_ -= it->first.size();
          it = queue_.erase(it);
        } else {
          ++it;
        }
      }
      if (!fits(size)) return abandon();
    }
    queued_bytes_ += size;
    queue_.emplace_back(std::move(text), droppable);
    if (queue_.size() == 1) write_next();
  }
  /// Closes the socket without a closing handshake (the client does not read, so it would
  /// never complete) and frees the queue but its front, which the pending write still uses.
  void abandon() {
    closed_ = true;
    log::warn("websocket_not_reading", {{"queued", std::to_string(queue_.size())},
                                        {"queued_bytes", std::to_string(queued_bytes_)}});
    if (queue_.size() > 1) queue_.erase(queue_.begin() + 1, queue_.end());
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

  void on_accept(beast::error_code ec) {
    if (ec) return fail(ec, "websocket accept");
    shared_.light.post([self = shared_from_this()] {
      self->handler_->on_open(self);
      net::post(self->ws_.get_executor(), [self] { self->do_read(); });
    });
  }
  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      closed_ = true;
      shared_.light.post([self = shared_from_this()] { self->handler_->on_close(self); });
      return fail(ec, "websocket read");
    }
    std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    shared_.light.post([self = shared_from_this(), text = std::move(text)] {
      self->handler_->on_message(self, text);
      net::post(self->ws_.get_executor(), [self] { self->do_read(); });
    });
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
    queued_bytes_ -= queue_.front().first.size();
    queue_.pop_front();
    if (!queue_.empty() && !closed_) write_next();
  }

  websocket::stream<Stream> ws_;
  net::steady_timer close_deadline_{ws_.get_executor()};
  beast::flat_buffer buffer_;
  std::shared_ptr<WsHandler> handler_;
  Shared& shared_;
  std::unique_ptr<Slot> slot_;
  std::deque<std::pair<std::string, bool>> queue_;  ///< (text, droppable); the front in flight
  std::size_t queued_bytes_ = 0;
  bool closed_ = false;
};

}  // namespace ankle::daemon::httpd
