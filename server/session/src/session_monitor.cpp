#include "ankle/session/session_monitor.hpp"

namespace ankle::session {
namespace {

using control::SessionState;

/// Why a session ended, for the history: the hazards of an abort (not the start-up latch,
/// which was there before it started), a stop, or its completion.
std::string end_reason(SessionState state, std::uint32_t latched_hazards) {
  std::string reason;
  if (state == SessionState::aborted) {
    const std::uint32_t restart = 1U << static_cast<unsigned>(safety::Hazard::restart);
    for (const auto& h : json::hazard_names(latched_hazards & ~restart))
      reason += (reason.empty() ? "" : ",") + h.get<std::string>();
  } else if (state == SessionState::stopped) {
    reason = "stop";
  } else if (state == SessionState::completed) {
    reason = "completed";
  }
  return reason;
}

}  // namespace

json::SessionContext MonitoredSession::context() const {
  json::SessionContext c;
  c.id = static_cast<std::int64_t>(info.id);
  c.patient_pseudonym = info.patient_pseudonym;
  c.started_by = info.started_by;
  c.started_unix_s = started_unix_s;
  return c;
}

SessionMonitor::SessionMonitor(const core::Kinematics& kinematics, double rate_hz,
                               SessionSink& sink, double publish_hz)
    : kinematics_(kinematics),
      rate_hz_(rate_hz),
      sink_(sink),
      publish_period_s_(1.0 / publish_hz) {}

void SessionMonitor::follow(SessionInfo info) {
  MonitoredSession m;
  m.recorder = std::make_unique<SessionRecorder>(*info.plan, kinematics_, rate_hz_);
  m.info = std::move(info);
  active_ = std::move(m);
}

bool SessionMonitor::forget(std::uint64_t id) {
  if (!active_ || active_->info.id != id || active_->started) return false;
  active_.reset();
  return true;
}

void SessionMonitor::on_event(const control::LoopEvent& e) {
  if (e.kind == control::EventKind::command_ack) {
    if (e.command == control::CommandKind::start && e.rejection == control::Rejection::none &&
        active_ && !active_->started && e.session_id == active_->info.id) {
      active_->started = true;
      active_->started_t_s = e.t_s;
      active_->started_unix_s = unix_at(e.t_s);
      sink_.started(*active_);
    }
    sink_.acknowledged(e);
  } else if (e.kind == control::EventKind::safety) {
    const nlohmann::json n = safety_notification(e.safety, e.session_id);
    std::optional<std::uint64_t> session;
    if (e.session_id != 0) session = e.session_id;
    if (active_ && session == active_->info.id) ++active_->safety_events;
    sink_.safety_event(e.safety, session, n);
    sink_.notify("safety", n);
  }
}

void SessionMonitor::on_sample(const control::TelemetrySample& s) {
  latest_ = s;
  has_latest_ = true;
  // A session's samples count from the start's acknowledgement on: the loop pushes it before
  // that cycle's sample, and a read takes the events first, so older samples may follow it.
  if (!active_ || !active_->started || s.session_id != active_->info.id ||
      s.t_s < active_->started_t_s)
    return;
  MonitoredSession& a = *active_;
  if (a.recorder->add(s)) {
    const RepetitionReport& r = a.recorder->last_repetition();
    a.repetitions_done = r.index + 1;
    const nlohmann::json report = json::repetition(r, unix_at(r.t_end_s));
    sink_.repetition(a, r, report);
    sink_.notify("session", json::repetition_event(a.context(), a.info.plan->spec(), report));
  }
  sink_.recorded(a, s);
  if (s.state == a.state) return;
  a.state = s.state;
  const double elapsed_s = s.t_s - a.started_t_s;
  sink_.state_changed(a, elapsed_s, unix_at(s.t_s));
  sink_.notify("session", json::session_state_event(
                              static_cast<std::int64_t>(a.info.id), a.info.patient_pseudonym,
                              s.state, a.repetitions_done, a.info.plan->spec().cycles, elapsed_s));
  if (control::is_terminal(s.state)) finish();
}

void SessionMonitor::finish() {
  const MonitoredSession& a = *active_;
  const double elapsed_s = latest_.t_s - a.started_t_s;
  const double ended_unix_s = unix_at(latest_.t_s);
  sink_.finished(a, end_reason(a.state, latest_.latched_hazards), elapsed_s, ended_unix_s);
  const json::SessionContext context = a.context();
  sink_.notify(
      "session",
      json::summary_event(context, json::session_summary(control::to_string(a.state), *a.info.plan,
                                                         a.recorder->repetitions(), elapsed_s,
                                                         a.safety_events, context, ended_unix_s)));
  active_.reset();
}

void SessionMonitor::publish_telemetry() {
  if (latest_.t_s - last_published_t_s_ < publish_period_s_ - 1e-6) return;
  last_published_t_s_ = latest_.t_s;
  // Stamped with the time it was measured, so a client on this machine can measure latency.
  sink_.notify("telemetry", json::telemetry(latest_, unix_at(latest_.t_s)));
}

}  // namespace ankle::session
