// ankle-ws-latency: N WebSocket clients subscribed to ankled's telemetry at R Hz for S seconds,
// each on its own thread; prints the latency from the sample (its wall-clock time,
// `sample_unix_s`) to its arrival at each client as one JSON line. A C++ client, so that the
// figure is the server's and not an interpreter's (bench/README.md).
#include <algorithm>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <iostream>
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

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string ws_ticket(net::io_context& ioc, const std::string& host, const std::string& port,
                      const std::string& token) {
  tcp::resolver resolver(ioc);
  beast::tcp_stream stream(ioc);
  stream.connect(resolver.resolve(host, port));
  http::request<http::string_body> req{http::verb::post, "/api/v1/auth/ws-ticket", 11};
  req.set(http::field::host, host);
  req.set(http::field::authorization, "Bearer " + token);
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  if (res.result() != http::status::ok)
    throw std::runtime_error("ws-ticket: HTTP " + std::to_string(res.result_int()) + " " +
                             res.body());
  return nlohmann::json::parse(res.body()).at("ticket").get<std::string>();
}

struct ClientResult {
  std::vector<double> latencies_s;
  std::string error;
};

void run_client(const std::string& host, const std::string& port, const std::string& token,
                double rate_hz, double seconds, ClientResult& out) {
  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    websocket::stream<beast::tcp_stream> ws(ioc);
    {
      // One unused ticket at a time: the server allows a token only a few (docs/security.md),
      // and every client here shares one token.
      static std::mutex one_ticket_at_a_time;
      const std::lock_guard lock(one_ticket_at_a_time);
      const std::string ticket = ws_ticket(ioc, host, port, token);
      beast::get_lowest_layer(ws).connect(resolver.resolve(host, port));
      ws.handshake(host, "/api/v1/ws?ticket=" + ticket);
    }
    ws.write(
        net::buffer(nlohmann::json{{"jsonrpc", "2.0"},
                                   {"id", 1},
                                   {"method", "subscribe"},
                                   {"params", {{"topics", {"telemetry"}}, {"rate_hz", rate_hz}}}}
                        .dump()));
    out.latencies_s.reserve(static_cast<std::size_t>(rate_hz * seconds * 1.2) + 16);
    const double end = unix_now_s() + seconds;
    beast::flat_buffer buffer;
    while (unix_now_s() < end) {
      ws.read(buffer);
      const double arrived = unix_now_s();
      const auto msg = nlohmann::json::parse(beast::buffers_to_string(buffer.data()));
      buffer.consume(buffer.size());
      if (msg.value("method", "") == "telemetry")
        out.latencies_s.push_back(arrived - msg.at("params").at("sample_unix_s").get<double>());
    }
    ws.close(websocket::close_code::normal);
  } catch (const std::exception& e) {
    out.error = e.what();
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ankle-ws-latency: WebSocket telemetry latency from sample to client");
  std::string address = "127.0.0.1:8080", token;
  int clients = 10;
  double rate_hz = 50.0, seconds = 10.0;
  app.add_option("--address", address, "HOST:PORT of ankled")->capture_default_str();
  app.add_option("--token", token, "an API token (POST /auth/login)")->required();
  app.add_option("--clients", clients, "WebSocket clients")->check(CLI::Range(1, 100));
  app.add_option("--rate-hz", rate_hz, "subscription rate")->check(CLI::Range(1.0, 100.0));
  app.add_option("--seconds", seconds, "how long to measure")->check(CLI::Range(1.0, 600.0));
  CLI11_PARSE(app, argc, argv);
  const auto colon = address.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "ankle-ws-latency: --address: expected HOST:PORT\n";
    return 2;
  }
  const std::string host = address.substr(0, colon), port = address.substr(colon + 1);

  std::vector<ClientResult> results(static_cast<std::size_t>(clients));
  std::vector<std::thread> threads;
  for (auto& r : results)
    threads.emplace_back([&, out = &r] { run_client(host, port, token, rate_hz, seconds, *out); });
  for (auto& t : threads)
    t.join();

  std::vector<double> all;
  std::size_t fewest = SIZE_MAX, most = 0;
  for (const auto& r : results) {
    if (!r.error.empty()) {
      std::cerr << "ankle-ws-latency: a client failed: " << r.error << '\n';
      return 1;
    }
    all.insert(all.end(), r.latencies_s.begin(), r.latencies_s.end());
    fewest = std::min(fewest, r.latencies_s.size());
    most = std::max(most, r.latencies_s.size());
  }
  if (all.empty()) {
    std::cerr << "ankle-ws-latency: no telemetry arrived\n";
    return 1;
  }
  nlohmann::json out = {{"clients", clients},
                        {"rate_hz", rate_hz},
                        {"seconds", seconds},
                        {"samples", all.size()},
                        {"samples_per_client_min", fewest},
                        {"samples_per_client_max", most}};
  out.update(ankle::bench::latency_summary_ms(std::move(all)));
  std::cout << out.dump() << '\n';
  return 0;
}
