// ankle-sim: the simulated ankle robot as a process on a loopback CAN bus, so a daemon in
// another process drives it exactly as it would drive the hardware.
//   ankle-sim --bus udp:127.0.0.1:47000 [--seed S] [--inject KIND[:NODE]@SECONDS]... [--duration-s
//   T]
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <thread>

#include "ankle/sim/sim_runner.hpp"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

int run(int argc, char** argv) {
  CLI::App app{"ankle-sim: the simulated ankle robot (3 CiA 402 drives, CiA 401 I/O) on a CAN bus"};
  std::string bus = "udp:127.0.0.1:47000";
  std::uint64_t seed = 1;
  std::vector<std::string> injects;
  double duration_s = 0.0;
  app.add_option("--bus", bus, "udp:127.0.0.1:PORT, socketcan:IFACE (default udp:127.0.0.1:47000)");
  app.add_option("--seed", seed, "random seed (load-cell noise)");
  app.add_option("--inject", injects, "fault KIND[:NODE]@SECONDS after start, repeatable");
  app.add_option("--duration-s", duration_s,
                 "exit after this many seconds (default: until signalled)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ankle-sim: error: " << e.what() << '\n';
    return 2;
  }
  std::vector<ankle::sim::FaultSpec> faults;
  ankle::sim::SimConfig config;
  config.seed = seed;
  std::unique_ptr<ankle::can::Transport> transport;
  try {
    for (const auto& text : injects)
      faults.push_back(ankle::sim::parse_fault(text));
    transport = ankle::can::open_transport(bus);
  } catch (const std::exception& e) {
    std::cerr << "ankle-sim: error: " << e.what() << '\n';
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ankle::sim::SimRunner runner(std::make_unique<ankle::sim::SimDevice>(config),
                               std::move(transport));
  for (const auto& f : faults)
    runner.inject(f);
  std::cerr << "ankle-sim: on " << bus << " (drives 1-3, I/O node 10), seed " << seed << ", "
            << faults.size() << " fault(s) scheduled\n";
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (duration_s > 0 &&
        std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(duration_s))
      break;
  }
  runner.stop();
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "ankle-sim: error: " << e.what() << '\n';
    return 1;
  }
}
