#include "ankle/device/device_stack.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "ankle/device/log.hpp"
#include "ankle/device/node_fields.hpp"

namespace ankle::daemon {
namespace {

double checked_rate_hz(double rate_hz) {
  if (!loop_rate_allowed(rate_hz))
    throw std::invalid_argument("device rate_hz must lie in " + loop_rate_range() + " Hz, got " +
                                std::to_string(rate_hz));
  return rate_hz;
}

}  // namespace

DeviceStack::DeviceStack(const DeviceOptions& o)
    : simulated_(o.can_uri.empty()),
      rate_hz_(checked_rate_hz(o.rate_hz)),
      kinematics_(o.geometry),
      supervisor_(o.limits, 1.0 / rate_hz_) {
  canopen::MasterConfig mc;
  mc.bus = o.bus;
  mc.cycle_hz = rate_hz_;
  mc.max_bus_load = o.max_bus_load;
  mc.master_heartbeat_consumer_ms = static_cast<std::uint16_t>(o.master_heartbeat_consumer_ms);
  std::string uri = o.can_uri;
  if (simulated_) {
    // One bus per process: two daemons on one machine never share a simulated robot.
    uri = "inproc:ankled-" + std::to_string(::getpid());
    sim::SimConfig config = o.sim;
    config.geometry = o.geometry;
    config.leg_travel = o.limits.stroke;
    sim::describe(config, o.bus);
    runner_ = std::make_unique<sim::SimRunner>(std::make_unique<sim::SimDevice>(config),
                                               can::open_transport(uri));
  }
  // Only the frames the master consumes reach it: on SocketCAN the kernel drops the rest.
  bus_ = can::open_transport(uri, canopen::receive_filters(mc));
  if (!o.can_log_path.empty()) {
    trace_ = std::make_shared<can::CandumpWriter>(o.can_log_path);
    trace_path_ = o.can_log_path;
    bus_ = std::make_unique<can::TracingTransport>(
        std::move(bus_), trace_, [this] { return trace_clock_ ? trace_clock_() : 0.0; });
  }
  master_ = std::make_unique<canopen::Master>(*bus_, mc);
  const auto boot_start = std::chrono::steady_clock::now();
  master_->boot();
  boot_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - boot_start).count();
  for (int slot = 0; slot < master_->slot_count(); ++slot) {
    const canopen::NodeIdentity& id = master_->identity(slot);
    const std::array<log::Field, 8> identity = identity_fields(id);
    std::vector<log::Field> line{log::Field("node", static_cast<int>(id.node))};
    line.insert(line.end(), identity.begin(), identity.end());
    log::write(log::Level::info, "node_identified", line);
  }
  // A drive without its own effort leaves a frozen load cell unseen while its leg stands
  // still: said here, and active programs are refused (docs/safety.md).
  const std::string no_effort = canopen::legs_without_effort(o.bus);
  log::info("device_booted", {{"boot_s", boot_s_},
                              {"bus_load", master_->bus_load()},
                              {"effort", no_effort.empty() ? "all" : "missing:" + no_effort}});
  control::EngineConfig engine_config;
  // The simulated drives' stiffness is known; hardware's drives hold their position (their
  // loops integrate), so nothing is compensated there.
  if (simulated_)
    engine_config.drive_stiffness_n_per_m = sim::drive_stiffness_n_per_mm(o.sim) * 1e3;
  engine_ = std::make_unique<control::SessionEngine>(*master_, kinematics_, supervisor_,
                                                     1.0 / rate_hz_, engine_config);
}

DeviceStack::~DeviceStack() {
  if (runner_) runner_->stop();
  flush_trace();
  // Said in the journal too, not only in the trace's last line (CandumpWriter): nobody reads
  // the trace to find out it is incomplete.
  if (trace_ && trace_->dropped() > 0)
    log::warn("can_trace_incomplete",
              {{"msg", "the CAN trace's writer fell behind the bus: frames were dropped from it"},
               {"dropped_frames", trace_->dropped()},
               {"path", trace_path_}});
}

double DeviceStack::use_stepped_simulator() {
  if (!simulated_) throw std::logic_error("simulated time needs the simulated device");
  auto [device, bus] = runner_->release();
  runner_.reset();
  stepper_ = std::make_unique<sim::SimStepper>(std::move(device), std::move(bus));
  const double now = stepper_->device().time_s();
  master_->restart_heartbeat_watch(now);
  return now;
}

void DeviceStack::step_simulation(double t_s) {
  // The simulator's own lock, shared only with inject_after(); never waited for here: a
  // cycle that finds it taken leaves the device's answer to the next one.
  const std::unique_lock lock(sim_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  if (!clock_tied_) {
    device_minus_loop_s_ = stepper_->device().time_s() - t_s;
    clock_tied_ = true;
  }
  stepper_->step(t_s + device_minus_loop_s_);
}

void DeviceStack::inject_after(sim::FaultSpec fault, double after_s) {
  if (!simulated_) throw std::logic_error("faults can only be injected into the simulated device");
  if (stepper_) {
    const std::lock_guard lock(sim_mutex_);
    fault.at_s = stepper_->device().time_s() + after_s;
    stepper_->device().inject(fault);
  } else {
    double now = 0.0;
    runner_->inspect([&now](const sim::SimDevice& d) { now = d.time_s(); });
    fault.at_s = now + after_s;
    runner_->inject(fault);
  }
}

void DeviceStack::relax_sim_patient() {
  if (!simulated_) return;
  if (stepper_) {
    const std::lock_guard lock(sim_mutex_);
    stepper_->device().relax_patient();
  } else {
    runner_->modify([](sim::SimDevice& d) { d.relax_patient(); });
  }
}

void DeviceStack::flush_trace() {
  if (trace_) trace_->flush();
}

}  // namespace ankle::daemon
