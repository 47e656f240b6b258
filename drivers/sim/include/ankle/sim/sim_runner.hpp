// Runs a SimDevice on a transport in its own thread, in real time: the device joins the bus
// as the whole robot (used by the tests and by `ankle-sim --bus URI`).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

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
  void stop();

 private:
  void run();
  std::unique_ptr<SimDevice> device_;
  std::unique_ptr<can::Transport> bus_;
  std::mutex mutex_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace ankle::sim
