// ankle-login-flood: the controlling tablet's WebSocket keep-alive round trip while N threads
// flood POST /auth/login with user names that change each time, each thread from its own
// loopback address (127.0.0.10, .11, ...), for S seconds; prints the round trips' p50, p99 and
// max and the flood's answers by status as one JSON line (bench/README.md, bench/login_flood.sh).
// A C++ client, so that the figure is the server's and not an interpreter's.
#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "latency_summary.hpp"

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

/// One request on `stream`; the answer's status and body.
std::pair<unsigned, std::string> post(beast::tcp_stream& stream, const std::string& host,
                                      const std::string& target, const std::string& token,
                                      const std::string& body) {
  http::request<http::string_body> req{http::verb::post, target, 11};
  req.set(http::field::host, host);
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  req.set(http::field::content_type, "application/json");
  req.body() = body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  return {res.result_int(), res.body()};
}

/// One thread of the flood: logins with a new user name each time, from `source`, on one
/// keep-alive connection (a new one when the server closes it).
void flood(const tcp::endpoint& server, const std::string& source, const std::string& host,
           int thread, const std::atomic<bool>& stop, std::map<unsigned, long>& statuses) {
  net::io_context ioc;
  long n = 0;
  while (!stop) {
    try {
      beast::tcp_stream stream(ioc);
      stream.socket().open(tcp::v4());
      stream.socket().bind(tcp::endpoint(net::ip::make_address(source), 0));
      stream.connect(server);
      while (!stop) {
        const std::string name = "flood" + std::to_string(thread) + "x" + std::to_string(n++);
        const auto [status, body] =
            post(stream, host, "/api/v1/auth/login", {},
                 nlohmann::json{{"username", name}, {"password", "not-the-password"}}.dump());
        ++statuses[status];
      }
    } catch (const std::exception&) {
      ++statuses[0];  // the connection closed (a 503 may close it): open another
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ankle-login-flood: the keep-alive round trip under a login flood");
  std::string address = "127.0.0.1:8080", token;
  int threads = 24;
  double seconds = 10.0, keepalive_hz = 10.0;
  app.add_option("--address", address, "HOST:PORT of ankled")->capture_default_str();
  app.add_option("--token", token, "a therapist's token (POST /auth/login)")->required();
  app.add_option("--threads", threads, "flooding threads")->check(CLI::Range(0, 200));
  app.add_option("--seconds", seconds, "how long to flood")->check(CLI::Range(1.0, 600.0));
  app.add_option("--keepalive-hz", keepalive_hz, "keep-alives a second")
      ->check(CLI::Range(1.0, 100.0));
  CLI11_PARSE(app, argc, argv);
  const auto colon = address.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "ankle-login-flood: --address: expected HOST:PORT\n";
    return 2;
  }
  const std::string host = address.substr(0, colon), port = address.substr(colon + 1);

  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    const auto endpoints = resolver.resolve(host, port);
    const tcp::endpoint server = *endpoints.begin();
    beast::tcp_stream rest(ioc);
    rest.connect(endpoints);
    const auto [status, body] = post(rest, host, "/api/v1/auth/ws-ticket", token, {});
    if (status != 200) throw std::runtime_error("ws-ticket: HTTP " + std::to_string(status));
    const std::string ticket = nlohmann::json::parse(body).at("ticket").get<std::string>();
    websocket::stream<beast::tcp_stream> ws(ioc);
    beast::get_lowest_layer(ws).connect(endpoints);
    ws.handshake(host, "/api/v1/ws?ticket=" + ticket);
    int id = 0;
    beast::flat_buffer buffer;
    // One request and its answer (notifications are not subscribed to: none come between).
    const auto call = [&](const char* method) {
      const int mine = ++id;
      ws.write(
          net::buffer(nlohmann::json{{"jsonrpc", "2.0"}, {"id", mine}, {"method", method}}.dump()));
      for (;;) {
        ws.read(buffer);
        const auto msg = nlohmann::json::parse(beast::buffers_to_string(buffer.data()));
        buffer.consume(buffer.size());
        if (msg.value("id", 0) == mine) return msg;
      }
    };
    if (!call("take_control").contains("result"))
      throw std::runtime_error("take_control refused: another tablet controls the device");

    std::atomic<bool> stop{false};
    std::vector<std::map<unsigned, long>> statuses(static_cast<std::size_t>(threads));
    std::vector<std::thread> flooders;
    for (int i = 0; i < threads; ++i)
      flooders.emplace_back([&, i] {
        flood(server, "127.0.0." + std::to_string(10 + i), host, i, stop,
              statuses[static_cast<std::size_t>(i)]);
      });
    std::vector<double> round_trips_s;
    const auto period = std::chrono::duration<double>(1.0 / keepalive_hz);
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    auto next = Clock::now();
    while (Clock::now() < end) {
      const auto sent = Clock::now();
      const auto answer = call("keepalive");
      round_trips_s.push_back(std::chrono::duration<double>(Clock::now() - sent).count());
      if (!answer.contains("result") || !answer["result"].value("controlling", false))
        throw std::runtime_error("the tablet lost control during the flood");
      next += std::chrono::duration_cast<Clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
    stop = true;
    for (auto& t : flooders)
      t.join();
    // No release_control: in a running session it would pause it, and the caller looks at
    // the session's state next (the dead-man pauses it 2 s after the last keep-alive).
    ws.close(websocket::close_code::normal);

    std::map<std::string, long> by_status;
    long logins = 0;
    for (const auto& s : statuses)
      for (const auto& [code, count] : s) {
        by_status[code == 0 ? "closed" : std::to_string(code)] += count;
        logins += code == 0 ? 0 : count;
      }
    nlohmann::json out = {{"threads", threads},
                          {"seconds", seconds},
                          {"keepalives", round_trips_s.size()},
                          {"logins", logins},
                          {"login_answers", by_status}};
    out.update(ankle::bench::latency_summary_ms(std::move(round_trips_s)));
    std::cout << out.dump() << '\n';
  } catch (const std::exception& e) {
    std::cerr << "ankle-login-flood: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
