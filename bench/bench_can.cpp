// can/*: frames per second through the in-process and UDP loopback buses (send on one node,
// receive on another, same thread, so the figure is the transport's cost, not scheduling).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <string>

#include "ankle/can/transport.hpp"

namespace {

using namespace ankle::can;

void run(benchmark::State& state, const std::string& uri) {
  auto a = open_transport(uri);
  auto b = open_transport(uri);
  Frame f;
  f.id = 0x181;
  f.dlc = 6;
  Frame got;
  // As on a running bus, the sender has heard from its peer (the UDP bus then sends to it only).
  (void)b->send(f);
  (void)a->receive(got, std::chrono::microseconds(100000));
  for (auto _ : state) {
    (void)a->send(f);
    if (b->receive(got, std::chrono::microseconds(100000))) state.SkipWithError("frame lost");
    benchmark::DoNotOptimize(got);
  }
  state.SetItemsProcessed(state.iterations());
}

void can_inproc(benchmark::State& state) {
  run(state, "inproc:bench");
}
BENCHMARK(can_inproc)->Name("can/inproc_frames");

void can_udp(benchmark::State& state) {
  run(state, "udp:127.0.0.1:" + std::to_string(41000 + (::getpid() % 500) * 8));
}
BENCHMARK(can_udp)->Name("can/udp_frames");

}  // namespace
