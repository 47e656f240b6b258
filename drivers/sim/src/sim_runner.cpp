#include "ankle/sim/sim_runner.hpp"

#include <pthread.h>

#include <sched.h>
#include <algorithm>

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
  // Stepped from its master's own thread after each cycle: no SYNC ever waits for it, so one
  // that comes overdue comes late from its master, and the drives held through the gap.
  device_->set_lone_sync(true);
  while (!bus_->receive(frame, std::chrono::microseconds(0)))
    device_->handle(frame, out_);
  device_->set_lone_sync(false);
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

void SimRunner::modify(const std::function<void(SimDevice&)>& f) {
  const std::lock_guard lock(mutex_);
  f(*device_);
}

void SimRunner::run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::vector<can::Frame> out;
  out.reserve(64);
  std::vector<can::Frame> batch;  // the frames that waited, taken in together
  batch.reserve(64);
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
    batch.clear();
    while (!ec) {
      batch.push_back(frame);
      ec = bus_->receive(frame, std::chrono::microseconds(0));
    }
    // A lone SYNC was sent about now; several were sent while this thread was kept waiting.
    device_->set_lone_sync(std::count_if(batch.begin(), batch.end(), [this](const can::Frame& f) {
                             return device_->is_sync(f);
                           }) == 1);
    for (const can::Frame& f : batch)
      device_->handle(f, out);
    device_->set_lone_sync(false);
    device_->advance_to(now, out);
    flush();
  }
}

}  // namespace ankle::sim
