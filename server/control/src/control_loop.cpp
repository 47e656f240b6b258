#include "ankle/control/control_loop.hpp"

#include <future>
#include <memory>
#include <stdexcept>

namespace ankle::control {
namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;
std::int64_t to_ns(const timespec& t) noexcept {
  return static_cast<std::int64_t>(t.tv_sec) * kNsPerS + t.tv_nsec;
}
std::int64_t now_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return to_ns(t);
}
}  // namespace

ControlLoop::ControlLoop(SessionEngine& engine, const LoopOptions& options)
    : engine_(engine), options_(options) {
  if (!(options.rate_hz >= 100.0 && options.rate_hz <= 1000.0))
    throw std::invalid_argument("loop rate_hz must lie in 100..1000, got " +
                                std::to_string(options.rate_hz));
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

void ControlLoop::publish_stats(const rt::JitterStats& jitter) noexcept {
  cycles_.store(jitter.count(), std::memory_order_relaxed);
  overruns_.store(jitter.overruns(), std::memory_order_relaxed);
  p50_.store(jitter.percentile_us(0.5), std::memory_order_relaxed);
  p99_.store(jitter.percentile_us(0.99), std::memory_order_relaxed);
  p999_.store(jitter.percentile_us(0.999), std::memory_order_relaxed);
  max_.store(jitter.worst_us(), std::memory_order_relaxed);
}

LoopStats ControlLoop::stats() const noexcept {
  LoopStats s;
  s.rate_hz = options_.rate_hz;
  s.cycles = cycles_.load(std::memory_order_relaxed);
  s.overruns = overruns_.load(std::memory_order_relaxed);
  s.jitter_p50_us = p50_.load(std::memory_order_relaxed);
  s.jitter_p99_us = p99_.load(std::memory_order_relaxed);
  s.jitter_p999_us = p999_.load(std::memory_order_relaxed);
  s.jitter_max_us = max_.load(std::memory_order_relaxed);
  s.cycle_max_us = cycle_max_.load(std::memory_order_relaxed);
  return s;
}

void ControlLoop::run(const AfterCycle& after_cycle) {
  // 40 kB of histogram: on the heap once, before the first cycle.
  auto jitter = std::make_unique<rt::JitterStats>();
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / options_.rate_hz));
  const auto publish_every = static_cast<std::uint64_t>(options_.rate_hz);
  rt::PeriodicTimer timer(period_ns);
  timer.start();
  const std::int64_t t0 = to_ns(epoch_);
  std::int64_t worst_cycle_ns = 0;
  std::uint64_t k = 0;
  while (running_.load(std::memory_order_acquire)) {
    const rt::PeriodicTimer::Tick tick = timer.wait();
    jitter->add(tick.lateness_ns, tick.overrun);
    const std::int64_t begin = now_ns();
    // The engine sees the scheduled time: plan samples stay evenly spaced despite jitter.
    const double t_s = static_cast<double>(begin - tick.lateness_ns - t0) * 1e-9;
    engine_.cycle(t_s);
    const std::int64_t took = now_ns() - begin;  // the loop's own work, not the hook's
    if (after_cycle) after_cycle(t_s);
    if (took > worst_cycle_ns) {
      worst_cycle_ns = took;
      cycle_max_.store(static_cast<double>(took) / 1000.0, std::memory_order_relaxed);
    }
    if (++k % publish_every == 0) publish_stats(*jitter);
  }
  publish_stats(*jitter);
}

}  // namespace ankle::control
