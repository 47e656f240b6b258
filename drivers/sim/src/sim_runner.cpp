#include "ankle/sim/sim_runner.hpp"

#include <pthread.h>
#include <sched.h>

#include <chrono>
#include <vector>

namespace ankle::sim {

SimRunner::SimRunner(std::unique_ptr<SimDevice> device, std::unique_ptr<can::Transport> bus)
    : device_(std::move(device)), bus_(std::move(bus)), thread_([this] { run(); }) {}

SimRunner::~SimRunner() {
  stop();
}

void SimRunner::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

std::pair<std::unique_ptr<SimDevice>, std::unique_ptr<can::Transport>> SimRunner::release() {
  stop();
  return {std::move(device_), std::move(bus_)};
}

SimStepper::SimStepper(std::unique_ptr<SimDevice> device, std::unique_ptr<can::Transport> bus)
    : device_(std::move(device)), bus_(std::move(bus)) {
  out_.reserve(64);
}

void SimStepper::step(double now_s) {
  can::Frame frame;
  device_->advance_to(now_s, out_);
  while (!bus_->receive(frame, std::chrono::microseconds(0)))
    device_->handle(frame, out_);
  for (const can::Frame& f : out_)
    (void)bus_->send(f);
  out_.clear();
}

void SimRunner::inject(const FaultSpec& fault) {
  const std::lock_guard lock(mutex_);
  device_->inject(fault);
}

bool SimRunner::set_realtime_priority(int priority) noexcept {
  sched_param param{};
  param.sched_priority = priority;
  return pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &param) == 0;
}

void SimRunner::set_reaction_sink(const ReactionSink& sink) {
  const std::lock_guard lock(mutex_);
  device_->set_reaction_sink(sink);
}

void SimRunner::inspect(const std::function<void(const SimDevice&)>& f) {
  const std::lock_guard lock(mutex_);
  f(*device_);
}

void SimRunner::run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::vector<can::Frame> out;
  out.reserve(64);
  auto flush = [&] {
    for (const can::Frame& f : out)
      (void)bus_->send(f);
    out.clear();
  };
  {
    const std::lock_guard lock(mutex_);
    device_->power_on(out);
  }
  flush();
  can::Frame frame;
  while (running_) {
    std::error_code ec = bus_->receive(frame, std::chrono::microseconds(1000));
    const std::lock_guard lock(mutex_);
    const double now = std::chrono::duration<double>(Clock::now() - start).count();
    // Everything that waited is taken in first, as received now: a thread kept off the CPU
    // for a while must not see its master's heartbeat as missing while it sits in the queue.
    device_->set_clock(now);
    while (!ec) {
      device_->handle(frame, out);
      ec = bus_->receive(frame, std::chrono::microseconds(0));
    }
    device_->advance_to(now, out);
    flush();
  }
}

}  // namespace ankle::sim
