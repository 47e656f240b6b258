// What the Beast sessions share (private to http_server.cpp): the error filter, the counters,
// the pools and registry every session reaches, and the conversions between Beast's messages
// and the application's plain HttpRequest/HttpResponse values.
#pragma once

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>

#include "ankle/device/log.hpp"
#include "ankle/http/http_values.hpp"
#include "ankle/http/server_options.hpp"
#include "connection_registry.hpp"
#include "worker_pool.hpp"

namespace ankle::daemon::httpd {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

template <class Stream>
constexpr bool kIsTls = std::is_same_v<Stream, TlsStream>;

inline void fail(beast::error_code ec, const char* what) {
  // Client-side ends are routine; log only what an operator could act on.
  if (ec == net::error::operation_aborted || ec == websocket::error::closed ||
      ec == beast::error::timeout || ec == net::error::eof || ec == net::error::connection_reset ||
      ec == http::error::end_of_stream || ec == net::ssl::error::stream_truncated ||
      ec == net::error::bad_descriptor)
    return;
  log::warn("http_error", {{"during", what}, {"error", ec.message()}});
}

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

inline int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/// Percent-decoding; nothing when malformed (the request is then a 400).
inline std::optional<std::string> url_decode(std::string_view s, bool plus_is_space) {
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

inline std::optional<HttpRequest> to_request(const http::request<http::string_body>& req,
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
  r.idempotency_key = std::string(req["Idempotency-Key"]);
  r.body = req.body();
  r.remote = remote;
  return r;
}

inline http::response<http::string_body> to_beast(const HttpResponse& r, unsigned version,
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

inline HttpResponse error_response(unsigned status, const char* code, const char* message) {
  return {status,
          "application/json",
          std::string(R"({"error":{"code":")") + code + R"(","message":")" + message + "\"}}",
          {}};
}

/// A worker pool's queue is full: the client may try again in a moment.
inline HttpResponse busy_response() {
  HttpResponse r = error_response(503, "busy", "the server is busy: try again in a moment");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}

/// A request in a reserved slot that is neither the e-stop nor the health check; `why` is the
/// limit that put the connection there ("connection_limit", "per_address_limit").
inline HttpResponse reserve_only_response(std::string_view why) {
  HttpResponse r = error_response(
      503, "too_many_connections",
      why == "per_address_limit"
          ? "every connection this address may have is in use: only the e-stop and the health "
            "check are served now"
          : "every connection slot is in use: only the e-stop and the health check are served now");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}

/// RFC 9112 §6.1 and §6.3: the one transfer coding a request may carry is chunked, once and
/// last, and only from HTTP/1.1 on; with any other list the body's end cannot be known the way
/// every proxy in front would know it (a smuggled request), so such a request is a 400 and the
/// connection is closed. Beast itself reads `chunked, identity` as a request without a body.
template <class Fields>
bool transfer_encoding_ok(const http::header<true, Fields>& h) {
  int fields = 0, chunked = 0;
  for (auto [it, end] = h.equal_range(http::field::transfer_encoding); it != end; ++it) {
    ++fields;
    std::string_view codings(it->value().data(), it->value().size());
    while (!codings.empty()) {
      const auto comma = codings.find(',');
      std::string_view coding = codings.substr(0, comma);
      while (!coding.empty() && (coding.front() == ' ' || coding.front() == '\t'))
        coding.remove_prefix(1);
      while (!coding.empty() && (coding.back() == ' ' || coding.back() == '\t'))
        coding.remove_suffix(1);
      if (!coding.empty()) {
        if (!beast::iequals(beast::string_view(coding.data(), coding.size()), "chunked"))
          return false;
        ++chunked;
      }
      if (comma == std::string_view::npos) break;
      codings.remove_prefix(comma + 1);
    }
  }
  return fields == 0 || (chunked == 1 && h.version() >= 11);
}

}  // namespace ankle::daemon::httpd
