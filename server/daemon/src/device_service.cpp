#include "ankle/daemon/device_service.hpp"

#include "device_report.hpp"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ankle/canopen/cia402.hpp"
#include "ankle/core/units.hpp"
#include "ankle/device/log.hpp"
#include "ankle/http/prometheus_text.hpp"
#include "ankle/json/control_json.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/json/record_json.hpp"
#include "ankle/session/ring_reader.hpp"

namespace ankle::daemon {
namespace {

using control::SessionState;
constexpr double kPublishHz = 100.0;

}  // namespace

DeviceService::DeviceService(const DeviceOptions& device, const control::LoopOptions& loop,
                             store::Store& store)
    : store_(store),
      limits_(device.limits),
      stack_(std::make_unique<DeviceStack>(device)),
      monitor_(stack_->kinematics(), stack_->rate_hz(), *this, kPublishHz) {
  // Every session the daemon runs has a dead-man, whether or not a tablet holds control.
  stack_->engine().arm_deadman(true);
  nodes_ = node_identities(stack_->master());
  driver_ = std::make_unique<LoopDriver>(*stack_, LoopDriver::Clock::monotonic, loop);
  if (!driver_->realtime().affinity_error.empty())
    log::warn("loop_not_pinned", {{"error", driver_->realtime().affinity_error}});
  hub_thread_ = std::thread([this] {
    (void)pthread_setname_np(pthread_self(), "ankled-hub");
    hub();
  });
}

DeviceService::~DeviceService() {
  running_ = false;
  stack_->engine().event_doorbell().ring();  // the hub need not wait out its period
  if (hub_thread_.joinable()) hub_thread_.join();
  driver_->stop();
}

void DeviceService::keepalive() noexcept {
  stack_->engine().keepalive(driver_->now_s());
}

double DeviceService::now_s() const noexcept {
  return driver_->now_s();
}

int DeviceService::subscribe(Listener listener) {
  const std::lock_guard lock(mutex_);
  const int id = next_listener_++;
  listeners_[id] = std::move(listener);
  return id;
}

void DeviceService::unsubscribe(int id) {
  const std::lock_guard lock(mutex_);
  listeners_.erase(id);
}

void DeviceService::publish(const std::string& topic, const nlohmann::json& params) {
  std::vector<Listener> targets;
  {
    const std::lock_guard lock(mutex_);
    for (const auto& [id, l] : listeners_)
      targets.push_back(l);
  }
  for (const auto& l : targets)
    l(topic, params);
}

CommandResult DeviceService::submit_and_wait(control::Command c) {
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

CommandResult DeviceService::command(control::CommandKind kind) {
  control::Command c;
  c.kind = kind;
  return submit_and_wait(c);
}

CommandResult DeviceService::session_command(std::int64_t session_id, control::CommandKind kind) {
  const std::lock_guard serial(session_mutex_);
  {
    const std::lock_guard lock(mutex_);
    const session::MonitoredSession* a = monitor_.active();
    if (a == nullptr || a->info.id != static_cast<std::uint64_t>(session_id))
      return {false, control::Rejection::wrong_state, false, latest_state()};
  }
  // A resume is a sign of life from the therapist: the dead-man counts from it.
  if (kind == control::CommandKind::resume) keepalive();
  return command(kind);
}

std::optional<std::int64_t> DeviceService::active_session() const {
  const std::lock_guard lock(mutex_);
  const session::MonitoredSession* a = monitor_.active();
  if (a == nullptr) return std::nullopt;
  return static_cast<std::int64_t>(a->info.id);
}

control::SessionState DeviceService::latest_state() const noexcept {
  const control::TelemetrySample* s = monitor_.latest();
  return s != nullptr ? s->state : SessionState::idle;
}

CommandResult DeviceService::start_session(std::int64_t session_id, const SessionProgram& program,
                                           const safety::SafetyLimits& limits,
                                           const SessionPeople& people) {
  // One start at a time, and no pause/stop in between: the loser of two simultaneous starts
  // finds the winner's session active and is refused before it touches the loop.
  const std::lock_guard serial(session_mutex_);
  const std::shared_ptr<const void> owner =
      program.plan ? std::shared_ptr<const void>(program.plan) : program.assessment;
  control::Command load;
  load.kind = control::CommandKind::load;
  load.plan = program.plan.get();
  load.assessment = program.plan ? nullptr : program.assessment.get();
  load.session_id = static_cast<std::uint64_t>(session_id);
  load.patient_limits = limits;
  {
    const std::lock_guard lock(mutex_);
    if (monitor_.active() != nullptr)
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
    monitor_.follow(std::move(info));
    shown_.fetch_add(1, std::memory_order_release);
  }
  keepalive();  // the dead-man counts from the start
  const CommandResult started = command(control::CommandKind::start);
  if (!started.accepted) {
    const std::lock_guard lock(mutex_);
    // Refused (an e-stop may have won the race): the session never ran and stays "created".
    // Unanswered, the loop may still start it: it stays active, so that stop reaches it.
    if (!started.timed_out && monitor_.forget(static_cast<std::uint64_t>(session_id)))
      shown_.fetch_add(1, std::memory_order_release);
    return started;
  }
  const std::lock_guard lock(mutex_);
  ++sessions_started_;
  return started;
}

std::shared_ptr<const std::string> DeviceService::current_device_body(
    double max_age_s) const noexcept {
  std::shared_ptr<const DeviceBody> b = device_body_.load(std::memory_order_acquire);
  if (!b || b->shown != shown_.load(std::memory_order_acquire) ||
      driver_->now_s() - b->built_s > max_age_s)
    return nullptr;
  return {b, &b->text};
}

std::shared_ptr<const std::string> DeviceService::device_body() const {
  auto b = std::make_shared<DeviceBody>();
  {
    const std::lock_guard lock(mutex_);
    b->shown = shown_.load(std::memory_order_acquire);
    b->built_s = driver_->now_s();
    b->text = device_json_locked().dump();
  }
  std::shared_ptr<const DeviceBody> built = std::move(b);
  device_body_.store(built, std::memory_order_release);
  return {built, &built->text};
}

nlohmann::json DeviceService::device_json() const {
  const std::lock_guard lock(mutex_);
  return device_json_locked();
}

nlohmann::json DeviceService::device_json_locked() const {
  static const control::TelemetrySample kNoSample;
  const control::TelemetrySample& s = monitor_.latest() != nullptr ? *monitor_.latest() : kNoSample;
  const session::MonitoredSession* a = monitor_.active();
  nlohmann::json drives = nlohmann::json::array();
  auto nmt = [&s](std::size_t slot) {
    return std::string(canopen::to_string(static_cast<canopen::NmtState>(s.nmt_state[slot])));
  };
  for (int i = 0; i < 3; ++i)
    drives.push_back({{"node", i + 1},
                      {"state", std::string(canopen::to_string(canopen::decode_statusword(
                                    s.statusword[static_cast<std::size_t>(i)])))},
                      {"nmt", nmt(static_cast<std::size_t>(i))}});
  nlohmann::json j = {
      {"state", std::string(control::to_string(s.state))},
      {"mode", stack_->simulated() ? "simulated" : "hardware"},
      {"pose_deg", json::degrees(s.measured_pose_rad)},
      {"displacement_mm", json::millimetres(s.actual_displacement_m)},
      {"force_n", s.force_n},
      {"strap_closed", s.strap_closed},
      {"buckle_powered", s.buckle_powered},
      {"stop_pressed", s.stop_pressed},
      {"drives", drives},
      {"io_nmt", nmt(3)},
      {"nodes", nodes_},
      {"faults", json::hazard_names(s.latched_hazards)},
      {"latched", s.latched},
      {"t_s", s.t_s},
      {"session_id", a != nullptr ? nlohmann::json(a->info.id) : nlohmann::json(nullptr)},
      {"io_known", s.io_known},
      {"live", monitor_.latest() != nullptr && driver_->now_s() - s.t_s < 0.5}};
  j["session"] = nullptr;
  if (a != nullptr) {
    const bool started = a->started && a->started_t_s >= 0.0;
    const core::Plan* plan = a->info.plan.get();
    nlohmann::json session = {
        {"id", a->info.id},
        {"patient_id", a->info.patient_id},
        {"patient_pseudonym", a->info.patient_pseudonym},
        {"started_by", a->info.started_by},
        {"kind", plan != nullptr ? "therapy" : "assessment"},
        {"state", std::string(control::to_string(started ? a->state : s.state))},
        {"started_t_s", started ? nlohmann::json(a->started_t_s) : nlohmann::json()},
        {"progress",
         {{"cycle", a->repetitions_done},
          {"cycles", plan != nullptr ? plan->spec().cycles : 0},
          {"elapsed_s", started ? s.t_s - a->started_t_s : 0.0},
          {"plan_t_s", s.session_id == a->info.id ? s.plan_t_s : 0.0}}}};
    if (plan != nullptr) {
      session["plan"] = json::plan_spec(plan->spec());
      session["duration_s"] = plan->duration_s();
    } else {
      const core::Assessment& as = *a->info.assessment;
      session["assessment"] = json::assessment_spec(as.spec());
      session["duration_s"] = as.max_duration_s();  // at most: it ends where the patient does
      nlohmann::json found = nlohmann::json::array();
      for (const core::DirectionResult& r : a->assessment.results)
        found.push_back(json::direction_result(r, as.spec().motion));
      session["assessment_directions"] = std::move(found);
    }
    j["session"] = std::move(session);
  }
  return j;
}

// The monitor's findings, under mutex_ (the hub holds it while it drains).

void DeviceService::notify(const std::string& topic, const nlohmann::json& params) {
  outbox_.emplace_back(topic, params);
}

void DeviceService::acknowledged(const control::LoopEvent& ack) {
  acks_[ack.command_id] = ack;
  acked_.notify_all();
}

void DeviceService::started(const session::MonitoredSession& a) {
  pending_rows_.clear();
  last_recorded_t_s_ = -1.0;
  store_write("session start", [&] {
    store_.set_session_started(static_cast<std::int64_t>(a.info.id), a.info.started_by,
                               a.started_unix_s);
  });
}

void DeviceService::recorded(const session::MonitoredSession& a,
                             const control::TelemetrySample& s) {
  if (last_recorded_t_s_ >= 0.0 &&
      s.t_s - last_recorded_t_s_ < 1.0 / store::kTelemetryRecordHz - 1e-6)
    return;
  last_recorded_t_s_ = s.t_s;
  pending_rows_.push_back(session::recorded_row(s, a.info.axis(), a.started_t_s));
}

void DeviceService::repetition(const session::MonitoredSession& a, const store::Repetition& r,
                               const nlohmann::json& /*report*/) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  store_write("repetition", [&] { store_.add_repetition(id, r); });
  const double elapsed_s = r.report.t_end_s - a.started_t_s;
  store_write("progress",
              [&] { store_.set_session_state(id, a.state, elapsed_s, a.repetitions_done); });
}

void DeviceService::state_changed(const session::MonitoredSession& a, double elapsed_s,
                                  double unix_s) {
  store_write("session state", [&] {
    store_.set_session_state(static_cast<std::int64_t>(a.info.id), a.state, elapsed_s,
                             a.repetitions_done, unix_s);
  });
}

void DeviceService::safety_event(const safety::SafetyEvent& e,
                                 std::optional<std::uint64_t> session_id,
                                 const nlohmann::json& notification) {
  log_safety_event(stack_->master(), e, notification);
  std::optional<std::int64_t> session;
  if (session_id) session = static_cast<std::int64_t>(*session_id);
  store_write("safety event",
              [&] { store_.add_safety_event(json::safety_event_record(e, session)); });
}

void DeviceService::finished(const session::MonitoredSession& a, const std::string& reason,
                             double /*elapsed_s*/, double /*ended_unix_s*/,
                             const nlohmann::json& /*assessment_result*/) {
  const auto id = static_cast<std::int64_t>(a.info.id);
  flush_telemetry(id);
  store_write("session end", [&] { store_.set_session_end_reason(id, reason); });
  if (a.info.assessment)
    store_write("assessment", [&] { store_.set_assessment_result(id, a.assessment_result()); });
  // loaded_program_ keeps the plan or assessment alive while the loop points at it.
}

void DeviceService::flush_telemetry(std::int64_t session_id) {
  store_write("telemetry", [&] { store_.add_telemetry(session_id, pending_rows_); });
  pending_rows_.clear();  // dropped on failure: control goes on without the recording
}

template <typename Write>
void DeviceService::store_write(const char* what, Write&& write) noexcept {
  // Under mutex_. Storage is not safety: a full disk or a broken database must not stop the
  // control loop or the session. The write is lost, counted, and the therapist warned.
  try {
    write();
  } catch (const std::exception& e) {
    ++store_failures_;
    const double now = driver_->now_s();
    if (now - last_store_warning_t_s_ < 10.0) return;  // one warning per 10 s, not per sample
    last_store_warning_t_s_ = now;
    log::warn("store_write_failed", {{"what", what}, {"failures", store_failures_}});
    try {
      const session::MonitoredSession* a = monitor_.active();
      outbox_.emplace_back(
          "safety",
          nlohmann::json{
              {"kind", "storage_failed"},
              {"action", "none"},
              {"warning", true},
              {"t_s", now},
              {"session_id", a != nullptr ? nlohmann::json(a->info.id) : nlohmann::json()},
              {"message", std::string("the ") + what +
                              " could not be saved: the recording is incomplete "
                              "(failed writes: " +
                              std::to_string(store_failures_) + ")"}});
    } catch (...) {  // out of memory while reporting: the count above still tells
    }
  } catch (...) {
    ++store_failures_;
  }
}

void DeviceService::hub() {
  double last_flush = 0.0;
  rt::Doorbell& doorbell = stack_->engine().event_doorbell();
  while (running_) {
    // Read before draining: an event the loop pushes after the drain ends the wait at once.
    const std::uint32_t rung = doorbell.count();
    std::vector<std::pair<std::string, nlohmann::json>> outbox;
    double last_published_t_s = 0.0;
    {
      std::unique_lock lock(mutex_);
      (void)monitor_.drain(stack_->engine(), driver_->now_s(), session::unix_now_s());
      shown_.fetch_add(1, std::memory_order_release);  // "live" and the time move even when idle
      const double now = driver_->now_s();
      if (const session::MonitoredSession* a = monitor_.active();
          a != nullptr && a->started && now - last_flush >= 1.0) {
        flush_telemetry(static_cast<std::int64_t>(a->info.id));
        last_flush = now;
      }
      outbox.swap(outbox_);
      last_published_t_s = monitor_.last_published_t_s();
    }
    // Listeners run without the lock: they may call back (device_json()).
    for (const auto& [topic, params] : outbox)
      publish(topic, params);
    // Events (acknowledgements, state changes, safety) wake the hub at once; telemetry is
    // collected when the next publication is due, so the published sample is at most one loop
    // period old and an idle device costs kPublishHz wake-ups a second, not one per cycle.
    const double since_publish_s = driver_->now_s() - last_published_t_s;
    const double wait_s = std::clamp(1.0 / kPublishHz - since_publish_s, 0.0005, 1.0 / kPublishHz);
    doorbell.wait_for(rung, std::chrono::nanoseconds(static_cast<std::int64_t>(wait_s * 1e9)));
  }
}

std::string DeviceService::metrics_text() const {
  const control::LoopStats st = driver_->stats();
  std::string out;
  using prometheus::counter;
  using prometheus::gauge;
  gauge(out, "ankled_loop_rate_hz", "Control loop rate.", st.rate_hz);
  counter(out, "ankled_loop_cycles_total", "Control loop cycles run.",
          static_cast<double>(st.cycles));
  counter(out, "ankled_loop_overruns_total", "Wake-ups late by a whole period or more.",
          static_cast<double>(st.overruns));
  gauge(out, "ankled_loop_jitter_p50_us", "Median wake-up lateness.", st.jitter_p50_us);
  gauge(out, "ankled_loop_jitter_p99_us", "99th percentile wake-up lateness.", st.jitter_p99_us);
  gauge(out, "ankled_loop_jitter_max_us", "Worst wake-up lateness.", st.jitter_max_us);
  gauge(out, "ankled_loop_cycle_max_us", "Longest cycle computation.", st.cycle_max_us);
  gauge(out, "ankled_loop_sched_fifo", "1 when the loop runs SCHED_FIFO.",
        driver_->realtime().sched_fifo ? 1 : 0);
  counter(out, "ankled_can_frames_received_total", "CAN frames the master received.",
          static_cast<double>(stack_->master().frames_received()));
  counter(out, "ankled_can_transport_errors_total",
          "CAN sends and receives that failed (interface down, transmit queue full).",
          static_cast<double>(stack_->master().transport_errors()));
  counter(out, "ankled_telemetry_dropped_total", "Telemetry samples the full ring refused.",
          static_cast<double>(stack_->engine().dropped_telemetry()));
  gauge(out, "ankled_bus_load_ratio", "Worst-case CAN bus load of the PDO configuration.",
        stack_->bus_load());
  const std::lock_guard lock(mutex_);
  counter(out, "ankled_sessions_started_total", "Sessions started since the daemon started.",
          static_cast<double>(sessions_started_));
  gauge(out, "ankled_session_active", "1 while a session runs.",
        monitor_.active() != nullptr ? 1 : 0);
  counter(out, "ankled_store_failures_total",
          "Store writes that failed (data dropped, control went on).",
          static_cast<double>(store_failures_));
  return out;
}

}  // namespace ankle::daemon
