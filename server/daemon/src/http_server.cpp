// The HTTP/WebSocket server (http_server.hpp): Beast sessions, the connection registry
// (limits, reserve, eviction) and the two worker pools.
#include "ankle/daemon/http_server.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <iterator>
#include <mutex>
#include <thread>
#include <type_traits>

#include "ankle/daemon/log.hpp"

namespace ankle::daemon {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;
using Clock = std::chrono::steady_clock;

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

void fail(beast::error_code ec, const char* what) {
  // Client-side ends are routine; log only what an operator could act on.
  if (ec == net::error::operation_aborted || ec == websocket::error::closed ||
      ec == beast::error::timeout || ec == net::error::eof || ec == net::error::connection_reset ||
      ec == http::error::end_of_stream || ec == net::ssl::error::stream_truncated ||
      ec == net::error::bad_descriptor)
    return;
  log::warn("http_error", {{"during", what}, {"error", ec.message()}});
}

// ---------------------------------------------------------------------------------------
// Worker pools: fixed threads, a bounded queue. The heavy pool runs at a lower CPU priority
// (nice), so that on a small machine the I/O threads win the CPU from a long plan check.

class WorkerPool {
 public:
  WorkerPool(const char* name, int threads, std::size_t queue_limit, int nice_increment)
      : limit_(queue_limit) {
    for (int i = 0; i < std::max(1, threads); ++i)
      threads_.emplace_back([this, name, nice_increment] {
        (void)pthread_setname_np(pthread_self(), name);
        // Linux: a thread's nice value is its own.
        if (nice_increment != 0)
          (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), nice_increment);
        work();
      });
  }
  ~WorkerPool() { stop(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Queues `job` unless the queue is full (the caller answers 503).
  bool try_post(std::function<void()> job) {
    {
      const std::lock_guard lock(mutex_);
      if (stopping_) return false;
      if (queue_.size() >= limit_) {
        ++rejected_;
        return false;
      }
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
    return true;
  }
  /// Queues beyond the limit: for callers that bound themselves (a WebSocket connection has
  /// at most one message in here).
  void post(std::function<void()> job) {
    {
      const std::lock_guard lock(mutex_);
      if (stopping_) return;
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
  }
  /// Lets the running jobs finish and drops the queued ones.
  void stop() {
    std::deque<std::function<void()>> dropped;
    {
      const std::lock_guard lock(mutex_);
      stopping_ = true;
      dropped.swap(queue_);
    }
    wake_.notify_all();
    for (auto& t : threads_)
      if (t.joinable()) t.join();
    threads_.clear();
  }
  [[nodiscard]] std::size_t queued() const {
    const std::lock_guard lock(mutex_);
    return queue_.size();
  }
  [[nodiscard]] int busy() const { return busy_.load(); }
  [[nodiscard]] std::uint64_t rejected() const {
    const std::lock_guard lock(mutex_);
    return rejected_;
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (stopping_) return;
        job = std::move(queue_.front());
        queue_.pop_front();
      }
      ++busy_;
      try {
        job();
      } catch (const std::exception& e) {
        log::error("worker_job_failed", {{"error", e.what()}});
      } catch (...) {
        log::error("worker_job_failed", {{"error", "unknown exception"}});
      }
      --busy_;
    }
  }

  const std::size_t limit_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  std::uint64_t rejected_ = 0;
  bool stopping_ = false;
  std::atomic<int> busy_{0};
  std::vector<std::thread> threads_;
};

// ---------------------------------------------------------------------------------------
// The connection registry: every open connection (HTTP or WebSocket), per address, and which
// are only waiting for a request header (those may be closed to make room).

class Evictable {
 public:
  virtual ~Evictable() = default;
  /// Closes the connection; thread-safe.
  virtual void evict() = 0;
};

class Registry {
 public:
  explicit Registry(const ServerOptions& o) : options_(o) {}

  struct Admission {
    std::uint64_t id = 0;
    bool reserve = false;              ///< beyond max_connections: e-stop or a valid token only
    const char* refused = nullptr;     ///< why not, when not
    std::shared_ptr<Evictable> evict;  ///< to close to make room
  };

  Admission admit(const std::string& address) {
    const std::lock_guard lock(mutex_);
    Admission a;
    const auto per = per_address_.find(address);
    if (per != per_address_.end() && per->second >= options_.max_connections_per_address) {
      a.refused = "per_address_limit";
      return a;
    }
    if (live_ >= options_.max_connections + options_.reserved_connections) {
      // Full: close the connection that has waited longest for a request header, one that never
      // sent a whole header first (slowloris), else an idle keep-alive one.
      auto best = entries_.end();
      for (auto it = entries_.begin(); it != entries_.end(); ++it) {
        const Entry& e = it->second;
        if (!e.waiting || e.evicting || e.websocket || e.conn.expired()) continue;
        if (best == entries_.end() || (!e.served && best->second.served) ||
            (e.served == best->second.served && e.waiting_since < best->second.waiting_since))
          best = it;
      }
      if (best == entries_.end() || !(a.evict = best->second.conn.lock())) {
        a.refused = "connection_limit";
        return a;
      }
      best->second.evicting = true;
      --live_;
      ++evicted_;
    }
    a.reserve = live_ >= options_.max_connections;
    a.id = next_id_++;
    Entry& e = entries_[a.id];
    e.address = address;
    e.waiting_since = Clock::now();
    ++live_;
    ++per_address_[address];
    return a;
  }
  void attach(std::uint64_t id, std::weak_ptr<Evictable> conn) {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(id); it != entries_.end()) it->second.conn = std::move(conn);
  }
  /// Whether the connection is waiting for (the rest of) a request header.
  void set_waiting(std::uint64_t id, bool waiting) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    if (!waiting) it->second.served = true;
    it->second.waiting = waiting;
    if (waiting) it->second.waiting_since = Clock::now();
  }
  /// A WebSocket now (it came with a valid ticket): never closed to make room.
  void set_websocket(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(id); it != entries_.end()) {
      it->second.websocket = true;
      it->second.waiting = false;
      it->second.conn.reset();
    }
  }
  void remove(std::uint64_t id) {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it == entries_.end()) return;
    if (!it->second.evicting) --live_;
    if (const auto per = per_address_.find(it->second.address);
        per != per_address_.end() && --per->second <= 0)
      per_address_.erase(per);
    entries_.erase(it);
  }
  [[nodiscard]] int open() const {
    const std::lock_guard lock(mutex_);
    return static_cast<int>(entries_.size());
  }
  [[nodiscard]] std::uint64_t evicted() const {
    const std::lock_guard lock(mutex_);
    return evicted_;
  }

 private:
  struct Entry {
    std::string address;
    std::weak_ptr<Evictable> conn;
    bool waiting = true;
    bool served = false;  ///< has sent a whole request header
    bool evicting = false;
    bool websocket = false;
    Clock::time_point waiting_since;
  };
  const ServerOptions& options_;
  mutable std::mutex mutex_;
  std::map<std::uint64_t, Entry> entries_;
  std::map<std::string, int> per_address_;
  std::uint64_t next_id_ = 1;
  int live_ = 0;  ///< entries not being closed to make room
  std::uint64_t evicted_ = 0;
};

/// A connection's place in the registry, released when the connection ends.
class Slot {
 public:
  Slot(Registry& registry, std::uint64_t id) : registry_(registry), id_(id) {}
  ~Slot() { registry_.remove(id_); }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;
  [[nodiscard]] std::uint64_t id() const { return id_; }
  [[nodiscard]] Registry& registry() const { return registry_; }

 private:
  Registry& registry_;
  std::uint64_t id_;
};

struct Counters {
  std::atomic<std::uint64_t> by_class[6]{};  // 1xx..5xx; [0] unused
  std::atomic<std::uint64_t> refused{0};
  std::atomic<std::uint64_t> followups_dropped{0};  ///< HttpResponse::after not run
};

/// What every session shares: the server's options, application, registry and pools.
struct Shared {
  const ServerOptions& options;
  const HttpApp& app;
  Registry& registry;
  Counters& counters;
  WorkerPool& light;
  WorkerPool& heavy;
};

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

/// A worker pool's queue is full: the client may try again in a moment.
HttpResponse busy_response() {
  HttpResponse r = error_response(503, "busy", "the server is busy: try again in a moment");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}

HttpResponse connection_limit_response() {
  HttpResponse r = error_response(503, "too_many_connections", "connection limit reached");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}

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

/// One HTTP connection over Stream (plain TCP or TLS), on its own strand. One request at a
/// time: the next is read only once this one's response is written.
template <class Stream>
class HttpSession : public Evictable, public std::enable_shared_from_this<HttpSession<Stream>> {
  using std::enable_shared_from_this<HttpSession<Stream>>::shared_from_this;

 public:
  /// `args` are the socket, and for TLS the SSL context after it.
  template <class... Args>
  HttpSession(Shared& shared, std::unique_ptr<Slot> slot, bool reserve, std::string remote,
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
    } else {
      slot_->registry().set_waiting(slot_->id(), true);
      beast::get_lowest_layer(stream_).expires_after(options().idle_timeout);
    }
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }
  void on_header(beast::error_code ec, std::size_t) {
    if (ec) return on_error(ec);
    first_ = false;
    slot_->registry().set_waiting(slot_->id(), false);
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
    beast::get_lowest_layer(stream_).expires_after(options().request_timeout);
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
    auto req = std::make_shared<http::request<http::string_body>>(parser_->release());
    keep_alive_ = req->keep_alive();
    auto request = to_request(*req, remote_);
    if (!request)
      return reply(error_response(400, "bad_request", "malformed request target"), false);
    if (websocket::is_upgrade(*req)) return upgrade(std::move(req), std::move(*request));
    Lane lane = Lane::light;
    if (shared_.app.lane) lane = shared_.app.lane(*request);
    if (lane == Lane::io) {
      HttpResponse res = handle(*request);
      if (res.after && !shared_.light.try_post(std::move(res.after))) {
        ++shared_.counters.followups_dropped;
        log::warn("followup_dropped", {{"method", request->method}, {"path", request->path}});
      }
      return reply(res, keep_alive_);
    }
    WorkerPool& pool = lane == Lane::heavy ? shared_.heavy : shared_.light;
    const bool queued = pool.try_post([self = shared_from_this(), request = std::move(*request)] {
      // A reserved slot serves the e-stop (above) and requests with a valid token only.
      const bool allowed = !self->reserve_ || (self->shared_.app.authenticated &&
                                               self->shared_.app.authenticated(request));
      if (!allowed) ++self->shared_.counters.refused;
      HttpResponse res = allowed ? self->handle(request) : connection_limit_response();
      std::function<void()> after = std::move(res.after);
      net::post(self->stream_.get_executor(), [self, allowed, res = std::move(res)] {
        self->reply(res, allowed && self->keep_alive_);
      });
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
    slot_->registry().set_websocket(slot_->id());
    std::make_shared<WsSession<Stream>>(std::move(stream_), handler, shared_, std::move(slot_))
        ->run(req);
  }
  void reply(const HttpResponse& r, bool keep_alive) {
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

  Stream stream_;
  beast::flat_buffer buffer_;
  Shared& shared_;
  std::unique_ptr<Slot> slot_;  ///< handed to the WebSocket on an upgrade
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::string remote_;
  bool reserve_;
  Clock::time_point header_deadline_;
  unsigned version_ = 11;
  bool keep_alive_ = false;
  bool first_ = true;
};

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
  std::string out =
      "# HELP ankled_http_responses_total HTTP responses by status class.\n"
      "# TYPE ankled_http_responses_total counter\n";
  for (int c = 1; c <= 5; ++c)
    out += "ankled_http_responses_total{class=\"" + std::to_string(c) + "xx\"} " +
           std::to_string(i.counters.by_class[c].load()) + "\n";
  auto metric = [&out](const char* name, const char* type, const char* help,
                       const std::string& value) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
           name + " " + value + "\n";
  };
  metric("ankled_http_connections", "gauge", "Open HTTP and WebSocket connections.",
         std::to_string(i.registry.open()));
  metric("ankled_http_connections_refused_total", "counter",
         "Connections refused at the connection or per-address limit, or in a reserved slot "
         "(503).",
         std::to_string(i.counters.refused.load()));
  metric("ankled_http_followups_dropped_total", "counter",
         "Work after an answer (the e-stop's audit entry) dropped because the light queue was "
         "full.",
         std::to_string(i.counters.followups_dropped.load()));
  metric("ankled_http_connections_evicted_total", "counter",
         "Connections closed while waiting for a request header, to make room.",
         std::to_string(i.registry.evicted()));
  out +=
      "# HELP ankled_http_workers_busy Requests running on a worker pool.\n"
      "# TYPE ankled_http_workers_busy gauge\n"
      "ankled_http_workers_busy{pool=\"light\"} " +
      std::to_string(i.light.busy()) + "\nankled_http_workers_busy{pool=\"heavy\"} " +
      std::to_string(i.heavy.busy()) +
      "\n# HELP ankled_http_queue Requests waiting for a worker.\n"
      "# TYPE ankled_http_queue gauge\n"
      "ankled_http_queue{pool=\"light\"} " +
      std::to_string(i.light.queued()) + "\nankled_http_queue{pool=\"heavy\"} " +
      std::to_string(i.heavy.queued()) +
      "\n# HELP ankled_http_queue_full_total Requests answered 503 because a pool's queue was "
      "full.\n# TYPE ankled_http_queue_full_total counter\n"
      "ankled_http_queue_full_total{pool=\"light\"} " +
      std::to_string(i.light.rejected()) + "\nankled_http_queue_full_total{pool=\"heavy\"} " +
      std::to_string(i.heavy.rejected()) + "\n";
  return out;
}

}  // namespace ankle::daemon
