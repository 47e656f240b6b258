#include "ankle/control/control_loop.hpp"

#include <pthread.h>

#include <cmath>
#include <future>
#include <memory>
#include <stdexcept>

namespace ankle::control {
namespace {
using rt::to_ns;
std::int64_t now_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return to_ns(t);
}
}  // namespace

ControlLoop::ControlLoop(SessionEngine& engine, const LoopOptions& options)
    : engine_(engine),
      options_(options),
      jitter_(std::make_unique<rt::JitterStats>()),
      cycle_(std::make_unique<rt::JitterStats>()) {
  if (!(engine.cycle_s() > 0.0 && std::isfinite(engine.cycle_s())))
    throw std::invalid_argument("control loop: the engine's cycle must be a positive period, got " +
                                std::to_string(engine.cycle_s()) + " s");
}

ControlLoop::~ControlLoop() {
  stop();
}

rt::RealtimeReport ControlLoop::start(AfterCycle after_cycle) {
  if (running_.exchange(true)) throw std::logic_error("control loop already running");
  auto report = std::make_shared<std::promise<rt::RealtimeReport>>();
  std::future<rt::RealtimeReport> ready = report->get_future();
  clock_gettime(CLOCK_MONOTONIC, &epoch_);
  thread_ = std::thread([this, report, after = std::move(after_cycle)]() mutable {
    (void)pthread_setname_np(pthread_self(), "ankled-loop");  // for top -H, perf, gdb
    rt::RealtimeReport r;
    if (options_.try_sched_fifo || options_.lock_memory || options_.cpu >= 0) {
      r = rt::configure_realtime_thread(options_.try_sched_fifo ? options_.priority : 0,
                                        options_.lock_memory, options_.cpu);
      if (!options_.try_sched_fifo) r.sched_error = "not requested";
    }
    report->set_value(r);
    run(after);
  });
  return ready.get();
}

void ControlLoop::stop() noexcept {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

double ControlLoop::now_s() const noexcept {
  return static_cast<double>(now_ns() - to_ns(epoch_)) * 1e-9;
}

LoopStats ControlLoop::stats() const noexcept {
  LoopStats s;
  s.rate_hz = 1.0 / engine_.cycle_s();
  s.cycles = jitter_->count();
  s.overruns = jitter_->overruns();
  s.jitter_p50_us = jitter_->percentile_us(0.5);
  s.jitter_p99_us = jitter_->percentile_us(0.99);
  s.jitter_p999_us = jitter_->percentile_us(0.999);
  s.jitter_max_us = jitter_->worst_us();
  s.cycle_max_us = cycle_max_.load(std::memory_order_relaxed);
  s.cycle_p50_us = cycle_->percentile_us(0.5);
  s.cycle_p99_us = cycle_->percentile_us(0.99);
  return s;
}

void ControlLoop::run(const AfterCycle& after_cycle) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 * engine_.cycle_s()));
  rt::PeriodicTimer timer(period_ns);
  timer.start();
  const std::int64_t t0 = to_ns(epoch_);
  std::int64_t worst_cycle_ns = 0;
  while (running_.load(std::memory_order_acquire)) {
    const rt::PeriodicTimer::Tick tick = timer.wait();
    jitter_->add(tick.lateness_ns, tick.overrun);
    const std::int64_t begin = now_ns();
    // The engine sees the scheduled time: plan samples stay evenly spaced despite jitter.
    const double t_s = static_cast<double>(begin - tick.lateness_ns - t0) * 1e-9;
    engine_.cycle(t_s);
    const std::int64_t took = now_ns() - begin;  // the loop's own work, not the hook's
    cycle_->add(took, false);
    if (after_cycle) after_cycle(t_s);
    if (took > worst_cycle_ns) {
      worst_cycle_ns = took;
      cycle_max_.store(static_cast<double>(took) / 1000.0, std::memory_order_relaxed);
    }
  }
}

}  // namespace ankle::control
