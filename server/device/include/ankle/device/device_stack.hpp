// Everything between the bus and the session engine, built once at start-up: the bus (the
// configured CAN interface, or an in-process bus with the simulated device on it), an
// optional candump trace, the booted CANopen master, the kinematics, the safety supervisor
// and the session engine. Start-up code: throws with context (BootError, TransportOpenError).
//
// The simulated device boots in its own thread like hardware, then is handed to whoever
// drives the loop and stepped right after each cycle: by the caller on simulated time
// (`--fast`), or by the real-time loop's after-cycle hook. Stepping it in the loop's thread
// keeps its answers in step with the SYNCs even when the machine stalls a thread (a shared
// 2-core VM does), as hardware answering in parallel would.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "ankle/can/candump.hpp"
#include "ankle/canopen/master.hpp"
#include "ankle/control/session_engine.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/device/loop_rate.hpp"
#include "ankle/safety/supervisor.hpp"
#include "ankle/sim/faults.hpp"
#include "ankle/sim/sim_runner.hpp"

namespace ankle::daemon {

struct DeviceOptions {
  std::string can_uri;  ///< empty: the simulated device on an in-process bus
  /// The nodes the master boots (the configuration's [[bus.node]]); the simulated device is
  /// made to match it (sim::SimConfig::from).
  canopen::BusDescription bus = canopen::BusDescription::simulated();
  sim::SimConfig sim;
  std::string can_log_path;  ///< candump trace of every frame the master sends and receives
  /// The control loop's rate, loop_rate.hpp's range: the one field the master's SYNC, the
  /// engine's cycle, the supervisor's windows and the real-time loop's period derive from.
  double rate_hz = kDefaultLoopRateHz;
  double max_bus_load = 0.8;  ///< refused above this share of the bus (docs/can.md)
  /// The nodes' consumer time for the master's heartbeat (0x1016:01), configured at boot.
  int master_heartbeat_consumer_ms = 150;
  core::Geometry geometry = core::Geometry::paper_default();
  safety::SafetyLimits limits;
};

class DeviceStack {
 public:
  /// Throws std::invalid_argument for a rate outside loop_rate.hpp's range.
  explicit DeviceStack(const DeviceOptions& options);
  ~DeviceStack();
  DeviceStack(const DeviceStack&) = delete;
  DeviceStack& operator=(const DeviceStack&) = delete;

  [[nodiscard]] bool simulated() const noexcept { return simulated_; }
  /// From now on the simulator is stepped by step_simulation() from the loop's thread after
  /// each cycle. Returns the simulated device's time now.
  double use_stepped_simulator();
  /// Lets the simulated device answer this cycle. `t_s` in the loop's clock: the first call
  /// ties that clock to the device's.
  void step_simulation(double t_s);
  /// Schedules a simulated fault `after_s` from now (real or simulated time alike).
  void inject_after(sim::FaultSpec fault, double after_s);
  /// A session starts: the simulated patient's relaxed lead-in (sim::PatientEffort::relax_from).
  /// Nothing on a real device.
  void relax_sim_patient();
  /// The time the candump trace stamps frames with: the loop's clock (set before it starts).
  void set_trace_clock(std::function<double()> clock) { trace_clock_ = std::move(clock); }
  void flush_trace();

  [[nodiscard]] canopen::Master& master() noexcept { return *master_; }
  [[nodiscard]] const core::Kinematics& kinematics() const noexcept { return kinematics_; }
  [[nodiscard]] safety::Supervisor& supervisor() noexcept { return supervisor_; }
  [[nodiscard]] control::SessionEngine& engine() noexcept { return *engine_; }
  [[nodiscard]] double rate_hz() const noexcept { return rate_hz_; }
  [[nodiscard]] double bus_load() const noexcept { return master_->bus_load(); }
  /// How long the master's boot took (every check of docs/can.md), s.
  [[nodiscard]] double boot_s() const noexcept { return boot_s_; }

 private:
  bool simulated_;
  double rate_hz_;
  double boot_s_ = 0.0;
  core::Kinematics kinematics_;
  safety::Supervisor supervisor_;
  std::function<double()> trace_clock_;
  std::mutex sim_mutex_;
  bool clock_tied_ = false;
  double device_minus_loop_s_ = 0.0;
  std::shared_ptr<can::CandumpWriter> trace_;  ///< its own thread writes the file
  std::string trace_path_;
  std::unique_ptr<sim::SimRunner> runner_;
  std::unique_ptr<sim::SimStepper> stepper_;
  std::unique_ptr<can::Transport> bus_;
  std::unique_ptr<canopen::Master> master_;
  std::unique_ptr<control::SessionEngine> engine_;
};

}  // namespace ankle::daemon
