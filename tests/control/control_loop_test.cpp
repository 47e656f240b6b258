// The real-time driver on the real clock, against the simulator in its own thread: the rate
// it keeps, its statistics, no allocation in the loop thread, and that a session gets through
// it from another thread only by the rings.
#include "ankle/control/control_loop.hpp"

#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "ankle/sim/sim_runner.hpp"
#include "support/alloc_counter.hpp"
#include "support/master_config.hpp"

namespace ankle::control {
namespace {

constexpr double kCycleS = 0.002;  // 500 Hz

class LoopTest : public ::testing::Test {
 protected:
  LoopTest()
      : uri_("inproc:loop-" + std::to_string(::getpid())),
        runner_(std::make_unique<sim::SimDevice>(), can::open_transport(uri_)),
        bus_(can::open_transport(uri_)),
        master_(*bus_, test::master_config()),
        supervisor_({}, kCycleS),
        engine_(master_, kinematics_, supervisor_, kCycleS) {
    master_.boot();
  }
  std::string uri_;
  sim::SimRunner runner_;
  std::unique_ptr<can::Transport> bus_;
  canopen::Master master_;
  core::Kinematics kinematics_{core::Geometry::paper_default()};
  safety::Supervisor supervisor_;
  SessionEngine engine_;
};

TEST_F(LoopTest, RunsAtItsEnginesCycleAndRefusesNone) {
  EXPECT_EQ(ControlLoop(engine_, {}).stats().rate_hz, 500.0);
  SessionEngine without_cycle(master_, kinematics_, supervisor_, 0.0);
  EXPECT_THROW(ControlLoop(without_cycle, {}), std::invalid_argument);
}

TEST_F(LoopTest, KeepsItsRateAllocatesNothingAndCarriesASessionThroughTheRings) {
  ControlLoop loop(engine_, {});
  std::size_t baseline = 0, cycles = 0, allocations = 0;
  const rt::RealtimeReport report = loop.start([&](double) {
    // Runs in the loop thread: from the 10th cycle on, nothing may allocate there.
    if (++cycles == 10) baseline = test::allocation_count();
    if (cycles > 10) allocations = test::allocation_count() - baseline;
  });
  EXPECT_TRUE(report.sched_fifo || !report.sched_error.empty()) << "reported either way";
  EXPECT_THROW(loop.start(), std::logic_error);

  // The non-real-time side: commands in, telemetry and events out.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::uint64_t id = 0;
  auto send = [&](CommandKind k) {
    Command c;
    c.kind = k;
    c.id = ++id;
    ASSERT_TRUE(engine_.submit(c));
  };
  send(CommandKind::reset);
  send(CommandKind::home);
  SessionState state = SessionState::idle;
  std::size_t samples = 0;
  std::string hazards;  // the safety events, to say why when it did not get ready
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (state != SessionState::ready && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    TelemetrySample s;
    while (engine_.pop_telemetry(s)) {
      state = s.state;
      ++samples;
    }
    LoopEvent e;
    while (engine_.pop_event(e)) {
      if (e.kind == EventKind::command_ack) {
        EXPECT_EQ(e.rejection, Rejection::none);
      }
      if (e.kind == EventKind::safety)
        hazards += std::string(safety::to_string(e.safety.kind)) + "@" +
                   std::to_string(e.safety.t_s) + " ";
    }
  }
  EXPECT_EQ(state, SessionState::ready) << hazards;
  const auto t0 = std::chrono::steady_clock::now();
  const double loop_t0 = loop.now_s();
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_NEAR(loop.now_s() - loop_t0,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.01);
  loop.stop();
  EXPECT_FALSE(loop.running());
  TelemetrySample rest;
  while (engine_.pop_telemetry(rest))
    ++samples;
  const LoopStats st = loop.stats();
  EXPECT_EQ(st.rate_hz, 500.0);
  EXPECT_EQ(st.cycles, cycles);
  EXPECT_GE(samples + engine_.dropped_telemetry(), cycles - 10);
  // The clock schedules absolute wake-ups: the count matches elapsed time (overruns skip).
  const double elapsed = loop_t0 + 1.1;
  EXPECT_NEAR(static_cast<double>(st.cycles + st.overruns), elapsed * 500.0, elapsed * 500.0 * 0.1);
  EXPECT_GE(st.jitter_max_us, st.jitter_p99_us);
  EXPECT_GE(st.jitter_p99_us, st.jitter_p50_us);
  EXPECT_GT(st.cycle_max_us, 0.0);
  EXPECT_GE(st.cycle_max_us + 1.0, st.cycle_p99_us) << "1 µs bins";
  EXPECT_GE(st.cycle_p99_us, st.cycle_p50_us);
  EXPECT_GT(st.cycle_p99_us, 0.0);
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace ankle::control
