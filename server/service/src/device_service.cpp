#include "ankle/service/device_service.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>

#include "ankle/device/log.hpp"
#include "ankle/service/boot_refusal.hpp"
#include "ankle/session/ring_reader.hpp"
#include "device_report.hpp"
#include "notifier.hpp"
#include "store_sink.hpp"

namespace ankle::daemon {
namespace {

using control::SessionState;
constexpr double kPublishHz = 100.0;

}  // namespace

DeviceService::DeviceService(const DeviceOptions& device, const control::LoopOptions& loop,
                             store::Store& store, std::vector<Listener> listeners,
                             ClinicRecords clinic_records)
    : limits_(device.limits),
      loop_rate_hz_(device.rate_hz),
      legs_without_effort_(canopen::legs_without_effort(device.bus)),
      simulated_(device.can_uri.empty()),
      kinematics_(device.geometry),
      notifier_(std::make_unique<Notifier>()),
      store_sink_(std::make_unique<StoreSink>(
          store, *notifier_, [this] { return now_s(); }, std::move(clinic_records))) {
  for (Listener& l : listeners)
    (void)notifier_->subscribe(std::move(l));
  try {
    stack_ = std::make_unique<DeviceStack>(device);
  } catch (const canopen::BootError& e) {
    // Refused: the stack is gone with its bus (nothing more goes out), and nothing will run.
    refusal_ = std::make_unique<const BootRefusal>(refusal_of(e));
    log_boot_refusal(*refusal_);
    return;
  }
  monitor_.emplace(kinematics_, stack_->rate_hz(), static_cast<session::SessionSink&>(*this),
                   kPublishHz);
  // Every session the daemon runs has a dead-man, whether or not a tablet holds control.
  stack_->engine().arm_deadman(true);
  auto nodes = std::make_shared<std::vector<canopen::NodeIdentity>>();
  for (int slot = 0; slot <= canopen::kDriveCount; ++slot)
    nodes->push_back(stack_->master().identity(slot));
  nodes_ = std::move(nodes);
  driver_ = std::make_unique<LoopDriver>(*stack_, LoopDriver::Clock::monotonic, loop);
  if (!driver_->realtime().affinity_error.empty())
    log::warn("loop_not_pinned", {{"error", driver_->realtime().affinity_error}});
  hub_thread_ = std::thread([this] {
    (void)pthread_setname_np(pthread_self(), "ankled-hub");
    hub();
  });
}

DeviceService::~DeviceService() {
  if (!stack_) return;  // refused: nothing runs
  running_ = false;
  stack_->engine().event_doorbell().ring();  // the hub need not wait out its period
  if (hub_thread_.joinable()) hub_thread_.join();
  driver_->stop();
}

void DeviceService::keepalive() noexcept {
  if (stack_) stack_->engine().keepalive(driver_->now_s());
}

double DeviceService::now_s() const noexcept {
  if (!driver_)
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - created_).count();
  return driver_->now_s();
}

int DeviceService::subscribe(Listener listener) {
  return notifier_->subscribe(std::move(listener));
}

void DeviceService::unsubscribe(int id) {
  notifier_->unsubscribe(id);
}

// --- Commands and sessions.

CommandResult DeviceService::submit_and_wait(control::Command c) {
  if (!stack_) return refused_result();
  std::unique_lock lock(mutex_);
  c.id = next_command_id_++;
  {
    const std::lock_guard submit(submit_mutex_);
    if (!stack_->engine().submit(c))
      return {false, control::Rejection::wrong_state, true, latest_state()};
  }
  const bool answered =
      acked_.wait_for(lock, std::chrono::seconds(1), [&] { return acks_.count(c.id) != 0; });
  if (!answered) return {false, control::Rejection::none, true, latest_state()};
  const control::LoopEvent e = acks_[c.id];
  acks_.erase(c.id);
  return {e.rejection == control::Rejection::none, e.rejection, false, e.to};
}

CommandResult DeviceService::refused_result() const noexcept {
  CommandResult r;
  r.device_refused = true;
  return r;
}

CommandResult DeviceService::command(control::CommandKind kind) {
  control::Command c;
  c.kind = kind;
  return submit_and_wait(c);
}

CommandResult DeviceService::session_command(std::int64_t session_id, control::CommandKind kind) {
  if (!stack_) return refused_result();
  const std::lock_guard serial(session_mutex_);
  {
    const std::lock_guard lock(mutex_);
    const session::MonitoredSession* a = monitor_->active();
    if (a == nullptr || a->info.id != static_cast<std::uint64_t>(session_id))
      return {false, control::Rejection::wrong_state, false, latest_state()};
  }
  // A resume is a sign of life from the therapist: the dead-man counts from it.
  if (kind == control::CommandKind::resume) keepalive();
  return command(kind);
}

std::optional<std::int64_t> DeviceService::active_session() const {
  if (!monitor_) return std::nullopt;
  const std::lock_guard lock(mutex_);
  const session::MonitoredSession* a = monitor_->active();
  if (a == nullptr) return std::nullopt;
  return static_cast<std::int64_t>(a->info.id);
}

control::SessionState DeviceService::latest_state() const noexcept {
  const control::TelemetrySample* s = monitor_ ? monitor_->latest() : nullptr;
  return s != nullptr ? s->state : SessionState::idle;
}

CommandResult DeviceService::start_session(std::int64_t session_id, const SessionProgram& program,
                                           const safety::SafetyLimits& limits,
                                           const SessionPeople& people) {
  // One start at a time, and no pause/stop in between: the loser of two simultaneous starts
  // finds the winner's session active and is refused before it touches the loop.
  if (!stack_) return refused_result();
  const std::lock_guard serial(session_mutex_);
  const std::shared_ptr<const void> owner = program.plan ? std::shared_ptr<const void>(program.plan)
                                            : program.assessment
                                                ? std::shared_ptr<const void>(program.assessment)
                                                : std::shared_ptr<const void>(program.active);
  control::Command load;
  load.kind = control::CommandKind::load;
  load.plan = program.plan.get();
  load.assessment = program.plan ? nullptr : program.assessment.get();
  load.active = program.plan || program.assessment ? nullptr : program.active.get();
  load.session_id = static_cast<std::uint64_t>(session_id);
  load.patient_limits = limits;
  {
    const std::lock_guard lock(mutex_);
    if (monitor_->active() != nullptr)
      return {false, control::Rejection::wrong_state, false, latest_state()};
  }
  const CommandResult loaded = submit_and_wait(load);
  if (loaded.timed_out) {
    // The loop may take the load later: keep the program alive for as long as the daemon runs.
    const std::lock_guard lock(mutex_);
    loaded_program_ = owner;
    abandoned_programs_.push_back(owner);
    return loaded;
  }
  if (!loaded.accepted) return loaded;  // refused: the loop still points at its old plan
  {
    const std::lock_guard lock(mutex_);
    // The loop acknowledged the load, so it no longer points at the previous program.
    loaded_program_ = owner;
  }
  if (loaded.state != SessionState::ready)
    return {false, control::Rejection::wrong_state, false, loaded.state};
  {
    const std::lock_guard lock(mutex_);
    session::SessionInfo info;
    info.id = static_cast<std::uint64_t>(session_id);
    info.patient_id = people.patient_id;
    info.patient_pseudonym = people.patient_pseudonym;
    info.started_by = people.started_by;
    info.plan = program.plan;
    info.assessment = program.plan ? nullptr : program.assessment;
    info.active = program.plan || program.assessment ? nullptr : program.active;
    monitor_->follow(std::move(info));
    changed();
  }
  keepalive();  // the dead-man counts from the start
  if (stack_)
    stack_->relax_sim_patient();  // a simulated patient relaxes for the zero, as they are asked to
  const CommandResult started = command(control::CommandKind::start);
  if (!started.accepted) {
    const std::lock_guard lock(mutex_);
    // Refused (an e-stop may have won the race): the session never ran and stays "created".
    // Unanswered, the loop may still start it: it stays active, so that stop reaches it.
    if (!started.timed_out && monitor_->forget(static_cast<std::uint64_t>(session_id))) changed();
    return started;
  }
  const std::lock_guard lock(mutex_);
  ++sessions_started_;
  return started;
}

// --- What the service reports.

DeviceStatus DeviceService::status() const {
  DeviceStatus st;
  st.simulated = simulated_;
  st.refusal = refusal_.get();
  if (refusal_) return st;  // never changes
  const std::lock_guard lock(mutex_);
  st.version = version_.load(std::memory_order_acquire);
  st.built_s = driver_->now_s();
  st.nodes = nodes_;
  if (const control::TelemetrySample* s = monitor_->latest()) {
    st.sample = *s;
    st.live = st.built_s - s->t_s < 0.5;
  }
  if (const session::MonitoredSession* a = monitor_->active()) {
    ActiveSession& as = st.session.emplace();
    as.info = a->info;
    as.started = a->started;
    as.started_t_s = a->started_t_s;
    as.state = a->state;
    as.repetitions_done = a->repetitions_done;
    as.assessment_results = a->assessment.results;
  }
  return st;
}

DeviceMetrics DeviceService::metrics() const {
  DeviceMetrics m;
  if (!stack_) {
    m.refused = true;
    return m;
  }
  m.loop = driver_->stats();
  m.sched_fifo = driver_->realtime().sched_fifo;
  m.can_frames_received = stack_->master().frames_received();
  m.can_transport_errors = stack_->master().transport_errors();
  m.telemetry_dropped = stack_->engine().dropped_telemetry();
  m.bus_load = stack_->bus_load();
  const std::lock_guard lock(mutex_);
  m.sessions_started = sessions_started_;
  m.session_active = monitor_->active() != nullptr;
  m.store_failures = store_sink_->failures();
  return m;
}

// --- The monitor's findings, under mutex_ (the hub holds it while it drains).

void DeviceService::notify(session::Notification notification) {
  // A record's notification follows the sink call that reported it (SessionSink): the store
  // keeps the record's writes and its outbox row in one transaction before anyone hears of it.
  store_sink_->record(notification);
  notifier_->post(std::move(notification));
}

void DeviceService::acknowledged(const control::LoopEvent& ack) {
  acks_[ack.command_id] = ack;
  acked_.notify_all();
}

void DeviceService::started(const session::MonitoredSession& a) {
  store_sink_->started(a);
}

void DeviceService::recorded(const session::MonitoredSession& a,
                             const control::TelemetrySample& s) {
  store_sink_->recorded(a, s);
}

void DeviceService::repetition(const session::MonitoredSession& a, const store::Repetition& r) {
  store_sink_->repetition(a, r);
}

void DeviceService::active_result(const session::MonitoredSession& a, const core::ActiveResult& r) {
  store_sink_->active_result(a, r);
}

void DeviceService::active_curve(const session::MonitoredSession& a, int result_idx,
                                 const session::ActiveCurve& curve) {
  store_sink_->active_curve(a, result_idx, curve);
}

void DeviceService::state_changed(const session::MonitoredSession& a, double elapsed_s,
                                  double unix_s) {
  store_sink_->state_changed(a, elapsed_s, unix_s);
}

void DeviceService::safety_event(const safety::SafetyEvent& e,
                                 const store::SafetyEventRecord& record) {
  log_safety_event(stack_->master(), e, record);
  store_sink_->safety_event(record);
}

void DeviceService::finished(const session::MonitoredSession& a, const std::string& reason,
                             double /*elapsed_s*/, double /*ended_unix_s*/) {
  store_sink_->finished(a, reason);
  // loaded_program_ keeps the plan or assessment alive while the loop points at it.
}

// --- The hub thread: drain the loop's rings, record, publish, sleep until the next event or
// publication.

void DeviceService::hub() {
  double last_flush = 0.0;
  rt::Doorbell& doorbell = stack_->engine().event_doorbell();
  while (running_) {
    // Read before draining: an event the loop pushes after the drain ends the wait at once.
    const std::uint32_t rung = doorbell.count();
    std::vector<Notifier::Notification> notifications;
    double last_published_t_s = 0.0;
    {
      const std::lock_guard lock(mutex_);
      (void)monitor_->drain(stack_->engine(), driver_->now_s(), session::unix_now_s());
      changed();  // "live" and the time move even when idle
      const double now = driver_->now_s();
      if (const session::MonitoredSession* a = monitor_->active();
          a != nullptr && a->started && now - last_flush >= 1.0) {
        store_sink_->flush_telemetry(a->info.id);
        last_flush = now;
      }
      notifications = notifier_->take();
      last_published_t_s = monitor_->last_published_t_s();
    }
    // Subscribers run without the lock: they may call back (status()).
    notifier_->publish(notifications);
    // Events (acknowledgements, state changes, safety) wake the hub at once; telemetry is
    // collected when the next publication is due, so the published sample is at most one loop
    // period old and an idle device costs kPublishHz wake-ups a second, not one per cycle.
    const double since_publish_s = driver_->now_s() - last_published_t_s;
    const double wait_s = std::clamp(1.0 / kPublishHz - since_publish_s, 0.0005, 1.0 / kPublishHz);
    doorbell.wait_for(rung, std::chrono::nanoseconds(static_cast<std::int64_t>(wait_s * 1e9)));
  }
}

}  // namespace ankle::daemon
