// One WebSocket connection (private to http_server.cpp).
#pragma once

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <string>
#include <utility>

#include "http/http_message.hpp"

namespace ankle::daemon::httpd {

/// One WebSocket connection over Stream (plain TCP or TLS), on its own strand. The handler
/// runs on the light pool, one call at a time: the next message is read only when the
/// handler is done with this one.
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
    queue_.pop_front();
    if (!queue_.empty() && !closed_) write_next();
  }

  websocket::stream<Stream> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<WsHandler> handler_;
  Shared& shared_;
  std::unique_ptr<Slot> slot_;
  std::deque<std::pair<std::string, bool>> queue_;
  bool closed_ = false;
};

}  // namespace ankle::daemon::httpd
