// ankle-loop-bench: the control loop's timing under load (bench/README.md). Runs
// the real ControlLoop at the given rate for the given time against the in-process simulated
// device (stepped after each cycle in the loop's thread, as in ankled), with a session in
// motion — the paper preset, or an admittance mode (isotonic, assist-as-needed) with a simulated
// patient who pushes — while busy threads load the other core(s); prints one JSON object:
// wake-up jitter p50/p99/p99.9/max, overruns, the cycle's own computing time (p50, p99, worst)
// and whether SCHED_FIFO and mlockall took effect. The admittance's cost in the loop is its
// mode's cycle time less the passive session's.
//   ankle-loop-bench [--rate-hz 500] [--seconds 60] [--load-threads 1]
//                    [--mode passive|isotonic|assist_as_needed]
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "ankle/control/control_loop.hpp"
#include "ankle/core/active_program.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/device/device_stack.hpp"
#include "ankle/device/loop_driver.hpp"
#include "ankle/json/control_json.hpp"

namespace {

void drain(ankle::control::SessionEngine& engine, ankle::control::SessionState& state,
           nlohmann::json& events) {
  ankle::control::TelemetrySample s;
  while (engine.pop_telemetry(s))
    state = s.state;
  ankle::control::LoopEvent e;
  while (engine.pop_event(e))
    if (e.kind == ankle::control::EventKind::safety &&
        e.safety.kind != ankle::safety::Hazard::restart)
      events.push_back(ankle::json::safety_event(e.safety));
}

// The admittance modes as bench_active.cpp runs them, long enough to outlast the measurement.
ankle::core::ActiveSpec admittance_spec(ankle::core::ActiveKind kind) {
  using namespace ankle::core;
  ActiveSpec s;
  s.kind = kind;
  if (kind == ActiveKind::isotonic) {
    s.isotonic.repetitions = 50;  // the most a session allows
    s.isotonic.duration_s = 600.0;
  } else {
    s.assist.plan = *preset("paper");
    s.assist.plan.cycles = 100;
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ankle;
  CLI::App app{"ankle-loop-bench: control-loop jitter against the simulated device under load"};
  double rate_hz = daemon::kDefaultLoopRateHz, seconds = 60.0;
  int load_threads = 1;
  std::string mode = "passive";
  app.add_option("--rate-hz", rate_hz, "loop rate, " + daemon::loop_rate_range() + " Hz")
      ->capture_default_str();
  app.add_option("--seconds", seconds, "how long to measure (default 60)");
  app.add_option("--load-threads", load_threads, "busy threads loading the CPU (default 1)");
  app.add_option("--mode", mode, "the session: passive (the paper preset) or an admittance mode")
      ->check(CLI::IsMember({"passive", "isotonic", "assist_as_needed"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const bool admittance = mode != "passive";

  daemon::DeviceOptions options;
  options.rate_hz = rate_hz;
  // The in-process bus has no bit rate; on a real 1 Mbit/s bus 1 kHz is refused (docs/can.md).
  options.max_bus_load = 10.0;
  if (admittance) {
    // A patient who pushes and lets go (8 N·m, 0.2 Hz) on plantar-/dorsiflexion, so that the
    // admittance moves the foot instead of holding it in its dead band.
    sim::EffortScript& push = options.sim.patient.effort[0];
    push.kind = sim::EffortKind::sinusoid;
    push.torque_nm = 8.0;
    push.frequency_hz = 0.2;
    options.sim.patient.effort_rest_s = 3.0;  // relaxed while the program takes its zero
  }
  daemon::DeviceStack device(options);
  control::SessionEngine& engine = device.engine();
  core::PlanSpec spec = *core::preset("paper");
  spec.cycles = 100;  // still in motion when the measurement ends
  const core::Plan plan(spec);
  std::optional<core::ActiveProgram> program;
  if (admittance)
    program.emplace(admittance_spec(mode == "isotonic" ? core::ActiveKind::isotonic
                                                       : core::ActiveKind::assist_as_needed),
                    core::default_rom_limits(), core::deg_to_rad(0.5), rate_hz);

  control::LoopOptions lo;
  lo.lock_memory = true;
  daemon::LoopDriver driver(device, daemon::LoopDriver::Clock::monotonic, lo);
  const rt::RealtimeReport& report = driver.realtime();
  std::uint64_t id = 0;
  auto send = [&](control::CommandKind k, const core::Plan* p = nullptr,
                  const core::ActiveProgram* active = nullptr) {
    control::Command c;
    c.kind = k;
    c.id = ++id;
    c.plan = p;
    c.active = active;
    c.session_id = 1;
    return engine.submit(c);
  };
  control::SessionState state = control::SessionState::idle;
  nlohmann::json events = nlohmann::json::array();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  (void)send(control::CommandKind::reset);
  if (admittance)
    (void)send(control::CommandKind::load, nullptr, &*program);
  else
    (void)send(control::CommandKind::load, &plan);
  (void)send(control::CommandKind::home);
  for (int k = 0; k < 500 && state != control::SessionState::ready; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    drain(engine, state, events);
  }
  if (admittance) device.relax_sim_patient();  // as ankled does at each start
  (void)send(control::CommandKind::start);

  std::atomic<bool> loading{true};
  std::vector<std::thread> load;
  for (int i = 0; i < load_threads; ++i)
    load.emplace_back([&loading] {
      volatile double x = 1.0;
      while (loading.load(std::memory_order_relaxed))
        x = x * 1.0000001 + 1e-9;
    });
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    drain(engine, state, events);
  }
  loading = false;
  for (auto& t : load)
    t.join();
  driver.stop();
  drain(engine, state, events);
  const control::LoopStats s = driver.stats();
  nlohmann::json out = json::loop_stats(s);
  out["seconds"] = seconds;
  out["load_threads"] = load_threads;
  out["mode"] = mode;
  out["session_state"] = std::string(control::to_string(state));
  out["safety_events"] = events;
  out["sched_fifo"] = report.sched_fifo;
  out["memory_locked"] = report.memory_locked;
  if (!report.sched_fifo) out["sched_error"] = report.sched_error;
  std::cout << out.dump() << '\n';
  return state == control::SessionState::running ? 0 : 1;
}
