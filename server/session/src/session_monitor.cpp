#include "ankle/session/session_monitor.hpp"

#include "ankle/json/control_json.hpp"

namespace ankle::session {
namespace {

using control::SessionState;

/// Why a session ended, for the history: the hazards of an abort (not the start-up latch,
/// which was there before it started), an active program's zero that found no rest, a stop, or
/// its completion.
std::string end_reason(SessionState state, std::uint64_t latched_hazards, bool not_at_rest) {
  std::string reason;
  if (state == SessionState::aborted) {
    const std::uint64_t restart = std::uint64_t{1}
                                  << static_cast<unsigned>(safety::Hazard::restart);
    for (const auto& h : json::hazard_names(latched_hazards & ~restart))
      reason += (reason.empty() ? "" : ",") + h.get<std::string>();
  } else if (state == SessionState::stopped && not_at_rest) {
    reason = "not_at_rest";
  } else if (state == SessionState::stopped) {
    reason = "stop";
  } else if (state == SessionState::completed) {
    reason = "completed";
  }
  return reason;
}

}  // namespace

void AssessmentRecord::add(const control::TelemetrySample& s, int axis) {
  if (s.assessment_sign == 0 || s.state != control::SessionState::running) return;
  const int sign = s.assessment_sign > 0 ? 1 : -1;
  // A direction's curve ends with its result (the way back is not part of it).
  for (const core::DirectionResult& r : results)
    if (r.sign == sign) return;
  std::vector<json::CurvePoint>& curve = curves[sign > 0 ? 0 : 1];
  const double angle = sign * s.measured_pose_rad[static_cast<std::size_t>(axis)];
  if (angle < (curve.empty() ? 0.0 : curve.back().angle_rad + kStepRad)) return;
  curve.push_back({angle, s.resistance_nm});
}

SessionContext MonitoredSession::context() const {
  SessionContext c;
  c.id = static_cast<std::int64_t>(info.id);
  c.patient_pseudonym = info.patient_pseudonym;
  c.started_by = info.started_by;
  c.started_unix_s = started_unix_s;
  return c;
}

store::AssessmentResult MonitoredSession::assessment_result() const {
  return json::assessment_record(info.assessment->spec(), assessment.results, assessment.curves,
                                 state);
}

SessionMonitor::SessionMonitor(const core::Kinematics& kinematics, double rate_hz,
                               SessionSink& sink, double publish_hz)
    : kinematics_(kinematics),
      rate_hz_(rate_hz),
      sink_(sink),
      publish_period_s_(1.0 / publish_hz) {}

void SessionMonitor::follow(SessionInfo info) {
  MonitoredSession m;
  if (info.plan) m.recorder = std::make_unique<SessionRecorder>(*info.plan, kinematics_, rate_hz_);
  if (info.active) m.active_curves = std::make_unique<ActiveCurveRecorder>(info.active->spec());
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
    SafetyNotice n{safety_record(e.safety, e.session_id)};
    if (active_ && e.session_id != 0 && e.session_id == active_->info.id) ++active_->safety_events;
    sink_.safety_event(e.safety, n.event);
    sink_.notify(std::move(n));
  } else if (e.kind == control::EventKind::assessment && active_ && active_->info.assessment &&
             e.session_id == active_->info.id) {
    MonitoredSession& a = *active_;
    a.assessment.results.push_back(e.assessment);
    sink_.assessed(a, e.assessment);
    sink_.notify(AssessmentDirectionNotice{static_cast<std::int64_t>(a.info.id),
                                           a.info.patient_pseudonym,
                                           a.info.assessment->spec().motion, e.assessment});
  } else if (e.kind == control::EventKind::active && active_ && active_->info.active &&
             e.session_id == active_->info.id) {
    MonitoredSession& a = *active_;
    a.active_results.push_back(e.active);
    a.repetitions_done = static_cast<int>(a.active_results.size());
    sink_.active_result(a, e.active);
    sink_.notify(ActiveResultNotice{static_cast<std::int64_t>(a.info.id), a.info.patient_pseudonym,
                                    e.active});
  }
}

void SessionMonitor::on_sample(const control::TelemetrySample& s) {
  const bool latch_changed = has_latest_ && s.latched != latest_.latched;
  latest_ = s;
  has_latest_ = true;
  // The sample in which a fault latches (or clears) is published whatever the rate: an
  // observer sees the latch at the time it happened, not at the next sample a late drain keeps.
  if (latch_changed) publish_latest();
  // A session's samples count from the start's acknowledgement on: the loop pushes it before
  // that cycle's sample, and a read takes the events first, so older samples may follow it.
  if (!active_ || !active_->started || s.session_id != active_->info.id ||
      s.t_s < active_->started_t_s)
    return;
  MonitoredSession& a = *active_;
  if (a.info.assessment) a.assessment.add(s, a.info.assessment->axis());
  // A curve ends with a sample past its contraction or stroke, which the loop pushed after
  // the result's event: the result is in by then.
  if (a.active_curves) place_curve(a.active_curves->add(s));
  if (a.recorder && a.recorder->add(s)) {
    const RepetitionReport& r = a.recorder->last_repetition();
    a.repetitions_done = r.index + 1;
    const store::Repetition repetition{r, unix_at(r.t_end_s)};
    sink_.repetition(a, repetition);
    sink_.notify(RepetitionNotice{a.context(), a.info.plan->spec(), repetition});
  }
  sink_.recorded(a, s);
  if (s.state == a.state) return;
  a.state = s.state;
  const double elapsed_s = s.t_s - a.started_t_s;
  sink_.state_changed(a, elapsed_s, unix_at(s.t_s));
  sink_.notify(SessionStateNotice{static_cast<std::int64_t>(a.info.id), a.info.patient_pseudonym,
                                  s.state, a.repetitions_done, cycles_of(a), elapsed_s});
  if (control::is_terminal(s.state)) finish();
}

int SessionMonitor::cycles_of(const MonitoredSession& a) const {
  return a.info.plan ? a.info.plan->spec().cycles : 0;
}

void SessionMonitor::place_curve(const std::optional<FinishedCurve>& curve) {
  if (!curve) return;
  const MonitoredSession& a = *active_;
  // The newest result of its index and sign: the curve ends after its result is in, and an
  // isometric session at several angles repeats each index and sign at each angle (the first
  // match put every angle's curve on the first angle's contractions).
  for (std::size_t i = a.active_results.size(); i-- > 0;) {
    const core::ActiveResult& r = a.active_results[i];
    if (r.index == curve->index && r.sign == curve->sign) {
      sink_.active_curve(a, static_cast<int>(i), curve->curve);
      return;
    }
  }
  // No result: a contraction or stroke the session's end cut short has none to belong to.
}

void SessionMonitor::finish() {
  if (active_->active_curves) place_curve(active_->active_curves->finish());
  const MonitoredSession& a = *active_;
  const double elapsed_s = latest_.t_s - a.started_t_s;
  const double ended_unix_s = unix_at(latest_.t_s);
  const std::string reason = end_reason(a.state, latest_.latched_hazards, latest_.not_at_rest);
  sink_.finished(a, reason, elapsed_s, ended_unix_s);
  const SessionEnd end{a.context(), ended_unix_s, elapsed_s, reason};
  if (a.info.assessment) {
    sink_.notify(AssessmentNotice{end, a.assessment_result()});
  } else if (a.info.active) {
    const core::ActiveSpec& spec = a.info.active->spec();
    sink_.notify(ActiveNotice{end, a.state, spec.kind, spec.motion, spec.side, a.active_results});
  } else {
    sink_.notify(SummaryNotice{
        a.context(),
        summarize(a.state, *a.info.plan, a.recorder->repetitions(), elapsed_s, a.safety_events),
        ended_unix_s});
  }
  active_.reset();
}

void SessionMonitor::publish_telemetry() {
  if (latest_.t_s - last_published_t_s_ < publish_period_s_ - 1e-6) return;
  publish_latest();
}

void SessionMonitor::publish_latest() {
  last_published_t_s_ = latest_.t_s;
  // Stamped with the time it was measured, so a client on this machine can measure latency.
  sink_.notify(TelemetryNotice{latest_, unix_at(latest_.t_s)});
}

}  // namespace ankle::session
