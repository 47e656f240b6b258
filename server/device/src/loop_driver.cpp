#include "ankle/device/loop_driver.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace ankle::daemon {

LoopDriver::LoopDriver(DeviceStack& device, Clock clock, const control::LoopOptions& options)
    : device_(device), clock_(clock) {
  if (clock_ == Clock::simulated) {
    t_s_ = device_.use_stepped_simulator();
    device_.set_trace_clock([this] { return t_s_; });
    return;
  }
  loop_ = std::make_unique<control::ControlLoop>(device_.engine(), options);
  device_.set_trace_clock([this] { return loop_->now_s(); });
  control::ControlLoop::AfterCycle after_cycle;
  if (device_.simulated()) {
    (void)device_.use_stepped_simulator();
    after_cycle = [this](double t_s) { device_.step_simulation(t_s); };
  }
  realtime_ = loop_->start(std::move(after_cycle));
}

LoopDriver::~LoopDriver() {
  stop();
}

double LoopDriver::now_s() const noexcept {
  return loop_ ? loop_->now_s() : t_s_;
}

void LoopDriver::advance(double seconds, double period_s, const std::function<void()>& between) {
  if (clock_ == Clock::simulated) {
    const double dt = 1.0 / device_.rate_hz();
    const auto cycles = static_cast<long>(std::ceil(seconds / dt));
    const long stride = std::max(1L, std::lround(period_s / dt));
    for (long k = 1; k <= cycles; ++k) {
      t_s_ += dt;
      device_.engine().cycle(t_s_);
      device_.step_simulation(t_s_);
      if (k % stride == 0) between();
    }
  } else {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::duration<double>(period_s));
      between();
    }
  }
  between();
}

control::LoopStats LoopDriver::stats() const {
  if (loop_) return loop_->stats();
  control::LoopStats s;
  s.rate_hz = device_.rate_hz();
  s.cycles = device_.engine().cycles();
  return s;
}

void LoopDriver::stop() noexcept {
  if (loop_) loop_->stop();
}

}  // namespace ankle::daemon
