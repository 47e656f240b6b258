// Runs a SimDevice on a transport in its own thread, in real time: the device joins the bus
// as the whole robot (used by the tests and by `ankle-sim --bus URI`).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>

#include "ankle/can/transport.hpp"
#include "ankle/sim/sim_device.hpp"

namespace ankle::sim {

class SimRunner {
 public:
  /// Powers the device on and starts serving `bus`.
  SimRunner(std::unique_ptr<SimDevice> device, std::unique_ptr<can::Transport> bus);
  ~SimRunner();
  SimRunner(const SimRunner&) = delete;
  SimRunner& operator=(const SimRunner&) = delete;

  /// Schedules a fault `fault.at_s` seconds after power-on (thread-safe).
  void inject(const FaultSpec& fault);
  /// Runs `f` on the device while the runner is paused (thread-safe).
  void inspect(const std::function<void(const SimDevice&)>& f);
  /// Runs `f` on the device while the runner is paused, which may change it (thread-safe).
  void modify(const std::function<void(SimDevice&)>& f);
  /// The nodes' reactions of their own, called in the runner's thread (thread-safe to set).
  void set_reaction_sink(const ReactionSink& sink);
  void stop();
  /// Runs the simulator's thread SCHED_FIFO at `priority` (below the control loop's), so a
  /// loaded machine cannot starve the simulated drives of their SYNC answers. False when not
  /// permitted (the thread then keeps the default policy).
  bool set_realtime_priority(int priority) noexcept;
  /// Stops the thread and hands back the device and its bus (e.g. to a SimStepper).
  std::pair<std::unique_ptr<SimDevice>, std::unique_ptr<can::Transport>> release();

 private:
  void run();
  std::unique_ptr<SimDevice> device_;
  std::unique_ptr<can::Transport> bus_;
  std::mutex mutex_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

/// Steps a SimDevice synchronously from the caller's thread on simulated time, for runs that
/// go as fast as the CPU allows and are the same every time. step(now) delivers every frame
/// waiting on the bus, advances the device to `now`, and sends its answers, so the master's
/// next poll() sees them.
class SimStepper {
 public:
  SimStepper(std::unique_ptr<SimDevice> device, std::unique_ptr<can::Transport> bus);
  void step(double now_s);
  [[nodiscard]] SimDevice& device() noexcept { return *device_; }

 private:
  std::unique_ptr<SimDevice> device_;
  std::unique_ptr<can::Transport> bus_;
  std::vector<can::Frame> out_;
};

}  // namespace ankle::sim
