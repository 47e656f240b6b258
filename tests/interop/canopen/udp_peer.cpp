// ankle-udp-bus-peer: this project's own `udp:` transport (drivers/can, the one ankled and
// ankle-sim use) as a command-line node, the other end for the test that the node-canopen
// adapter (udp_bus.js) moves every frame byte for byte.
//   ankle-udp-bus-peer --bus udp:127.0.0.1:PORT --receive N [--timeout-s T]
//       prints "ready", then each frame it receives as a candump line, until N frames
//       (exit 0) or T seconds (exit 1);
//   ankle-udp-bus-peer --bus udp:127.0.0.1:PORT --send [--timeout-s T]
//       sends each candump line (`ID#HEX`, optionally after a time stamp and an interface) read
//       from standard input, pausing now and then so that a receiver's socket buffer keeps up.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>

#include "ankle/can/candump.hpp"
#include "ankle/can/transport.hpp"

namespace {

using Clock = std::chrono::steady_clock;

int receive(ankle::can::Transport& bus, long count, double timeout_s) {
  std::cout << "ready" << std::endl;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  long got = 0;
  while (got < count) {
    const auto left =
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      std::cerr << "ankle-udp-bus-peer: " << got << " of " << count << " frames in " << timeout_s
                << " s\n";
      return 1;
    }
    ankle::can::Frame f;
    const std::error_code ec = bus.receive(f, left);
    if (ec == ankle::can::TransportError::timeout) continue;
    if (ec) {
      std::cerr << "ankle-udp-bus-peer: receive: " << ec.message() << "\n";
      return 1;
    }
    std::cout << ankle::can::format_candump(0.0, "can0", f) << "\n";
    ++got;
  }
  std::cout.flush();
  return 0;
}

int send(ankle::can::Transport& bus) {
  std::string line;
  long sent = 0;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    // A bare `ID#HEX` becomes a whole candump record for the project's own parser.
    const std::string record = line.front() == '(' ? line : "(0.000000) can0 " + line;
    const auto parsed = ankle::can::parse_candump(record);
    if (!parsed) {
      std::cerr << "ankle-udp-bus-peer: not a candump record: " << line << "\n";
      return 2;
    }
    if (const std::error_code ec = bus.send(parsed->frame)) {
      std::cerr << "ankle-udp-bus-peer: send: " << ec.message() << "\n";
      return 1;
    }
    if (++sent % 32 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::cout << "sent " << sent << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string uri;
  long count = -1;
  bool sending = false;
  double timeout_s = 30.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--bus" && has_value) {
      uri = argv[++i];
    } else if (a == "--receive" && has_value) {
      count = std::stol(argv[++i]);
    } else if (a == "--send") {
      sending = true;
    } else if (a == "--timeout-s" && has_value) {
      timeout_s = std::stod(argv[++i]);
    } else {
      std::cerr << "usage: ankle-udp-bus-peer --bus URI (--receive N | --send) [--timeout-s T]\n";
      return 2;
    }
  }
  if (uri.empty() || (count < 0) == !sending) {
    std::cerr << "ankle-udp-bus-peer: --bus and one of --receive N or --send are needed\n";
    return 2;
  }
  try {
    const auto bus = ankle::can::open_transport(uri);
    return sending ? send(*bus) : receive(*bus, count, timeout_s);
  } catch (const std::exception& e) {
    std::cerr << "ankle-udp-bus-peer: " << e.what() << "\n";
    return 1;
  }
}
