// The one consumer of the control loop's rings (docs/architecture.md, data path). It follows
// the session the loop runs — its start as the loop acknowledged it, its states, repetitions,
// safety events and end — and hands what it finds to a sink: the daemon's store and WebSocket
// hub (and through it DDS) for `ankled serve`, the report and DDS for `ankled run`. Both
// therefore see the same samples in the same order, stamped with the same times, and publish
// the same notifications, as typed values (notification.hpp): their JSON is the WebSocket's,
// their IDL samples DDS's. Non-real-time: it allocates. Not thread-safe: the caller serialises.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ankle/control/loop_types.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/recording/active_record.hpp"
#include "ankle/recording/session_recorder.hpp"
#include "ankle/records/records.hpp"
#include "ankle/session/notification.hpp"
#include "ankle/session/ring_reader.hpp"

namespace ankle::session {

/// What the caller knows of a session before the loop starts it.
struct SessionInfo {
  std::uint64_t id = 0;  ///< the loop's session id (0 is "no session")
  std::int64_t patient_id = 0;
  std::string patient_pseudonym;  ///< the patient appears in notifications only by this
  std::string started_by;         ///< the user who starts it
  /// What it runs: a plan (a therapy session) or an assessment, never both.
  std::shared_ptr<const core::Plan> plan;
  std::shared_ptr<const core::Assessment> assessment;
  /// Or an active program (isometric, isokinetic).
  std::shared_ptr<const core::ActiveProgram> active;
  /// The pose axis it moves.
  [[nodiscard]] int axis() const noexcept {
    return plan ? plan->axis() : assessment ? assessment->axis() : active->axis();
  }
};

/// What an assessment session found so far: each direction's result, as the loop reported it,
/// and the torque–angle curve of each direction's way out (one point per 0.1°).
struct AssessmentRecord {
  std::vector<core::DirectionResult> results;
  std::array<std::vector<json::CurvePoint>, 2> curves;  ///< positive, negative direction
  /// Adds the sample's point when it lies further out than the curve's last one.
  void add(const control::TelemetrySample& s, int axis);
  static constexpr double kStepRad = 0.0017453292519943296;  ///< 0.1°
};

/// The session being followed.
struct MonitoredSession {
  SessionInfo info;
  std::unique_ptr<SessionRecorder> recorder;           ///< a therapy session's
  AssessmentRecord assessment;                         ///< an assessment session's
  std::vector<core::ActiveResult> active_results;      ///< an active session's, as they ended
  std::unique_ptr<ActiveCurveRecorder> active_curves;  ///< an active session's
  bool started = false;                                ///< the loop acknowledged its start
  double started_t_s = -1.0;                           ///< loop time of that acknowledgement
  double started_unix_s = 0.0;                         ///< and its wall-clock time
  control::SessionState state = control::SessionState::ready;  ///< as of the latest sample
  int repetitions_done = 0;
  int safety_events = 0;  ///< while the loop had it loaded

  /// Who and when, as the notifications carry it.
  [[nodiscard]] SessionContext context() const;
  /// An assessment session's result so far, with the state it is in as its outcome.
  [[nodiscard]] store::AssessmentResult assessment_result() const;
};

/// Where a monitor's findings go. Every call comes from SessionMonitor::drain(), in the order
/// the loop produced what it reports. A call that reports a record (safety_event, repetition,
/// state_changed, finished) is followed at once by the notification that tells it, so that a
/// sink may keep the record's writes until then (the daemon's store writes them with their
/// clinic outbox row in one transaction).
class SessionSink {
 public:
  virtual ~SessionSink() = default;
  /// A notification for clients (notification.hpp): telemetry (the newest sample of a drain,
  /// at most `publish_hz`, and every sample in which `latched` changed), the session's state,
  /// repetitions, assessment directions and end, and safety events.
  virtual void notify(Notification notification) = 0;
  /// Any command's acknowledgement (accepted or refused).
  virtual void acknowledged(const control::LoopEvent& /*ack*/) {}
  /// The followed session started: the loop acknowledged its start.
  virtual void started(const MonitoredSession& /*session*/) {}
  /// Each sample of the followed session from its start to its end, both included.
  virtual void recorded(const MonitoredSession& /*session*/,
                        const control::TelemetrySample& /*s*/) {}
  /// One direction of an assessment ended.
  virtual void assessed(const MonitoredSession& /*session*/, const core::DirectionResult& /*r*/) {}
  /// A repetition ended, at `r.ended_unix_s`.
  virtual void repetition(const MonitoredSession& /*session*/, const store::Repetition& /*r*/) {}
  /// A contraction or stroke of an active program ended.
  virtual void active_result(const MonitoredSession& /*session*/, const core::ActiveResult& /*r*/) {
  }
  /// The curve of an active session's result `result_idx` (its position in
  /// `session.active_results`) is complete: it comes after the result.
  virtual void active_curve(const MonitoredSession& /*session*/, int /*result_idx*/,
                            const ActiveCurve& /*curve*/) {}
  /// The followed session's state changed to `session.state`, `elapsed_s` after its start.
  virtual void state_changed(const MonitoredSession& /*session*/, double /*elapsed_s*/,
                             double /*unix_s*/) {}
  /// A safety event; `record` is it in the API's units, with the session the loop had loaded
  /// (none: no session).
  virtual void safety_event(const safety::SafetyEvent& /*e*/,
                            const store::SafetyEventRecord& /*record*/) {}
  /// The followed session ended (`session.state` is terminal). `reason`: "completed", "stop",
  /// or the hazards of an abort, comma-separated (not the start-up latch). An assessment's
  /// result is `session.assessment_result()`.
  virtual void finished(const MonitoredSession& /*session*/, const std::string& /*reason*/,
                        double /*elapsed_s*/, double /*ended_unix_s*/) {}
};

class SessionMonitor {
 public:
  /// `rate_hz`: the loop rate the samples come at. The sink must outlive the monitor.
  SessionMonitor(const core::Kinematics& kinematics, double rate_hz, SessionSink& sink,
                 double publish_hz = 100.0);

  /// Follows `info` from now on: it starts when the loop acknowledges a start for its id.
  /// Replaces a session that never started.
  void follow(SessionInfo info);
  /// Stops following session `id` if it has not started (its start was refused). Returns
  /// whether it did.
  bool forget(std::uint64_t id);

  /// Reads both rings (events, then samples: ring_reader.hpp) at loop time `loop_now_s`,
  /// which is `unix_now_s` on the wall clock; then publishes the newest sample if it is due.
  /// Returns the number of samples read.
  template <typename Rings>
  std::size_t drain(Rings& rings, double loop_now_s, double unix_now_s) {
    loop_now_s_ = loop_now_s;
    unix_now_s_ = unix_now_s;
    const std::size_t n = drain_rings(
        rings, [this](const control::LoopEvent& e) { on_event(e); },
        [this](const control::TelemetrySample& s) { on_sample(s); });
    if (n > 0) publish_telemetry();
    return n;
  }

  /// The followed session, if any (it is dropped when it ends).
  [[nodiscard]] const MonitoredSession* active() const noexcept {
    return active_ ? &*active_ : nullptr;
  }
  /// The newest sample read, if any.
  [[nodiscard]] const control::TelemetrySample* latest() const noexcept {
    return has_latest_ ? &latest_ : nullptr;
  }
  /// Loop time of the last telemetry notification (negative before the first).
  [[nodiscard]] double last_published_t_s() const noexcept { return last_published_t_s_; }
  /// The wall-clock time of loop time `loop_t_s`, by the clocks of the current drain.
  [[nodiscard]] double unix_at(double loop_t_s) const noexcept {
    return session::unix_at(loop_t_s, loop_now_s_, unix_now_s_);
  }

 private:
  void on_event(const control::LoopEvent& e);
  void on_sample(const control::TelemetrySample& s);
  void finish();
  /// Hands a finished curve to the sink beside the result it belongs to, if that is in.
  void place_curve(const std::optional<FinishedCurve>& curve);
  [[nodiscard]] int cycles_of(const MonitoredSession& a) const;
  void publish_telemetry();
  void publish_latest();

  const core::Kinematics& kinematics_;
  double rate_hz_;
  SessionSink& sink_;
  double publish_period_s_;
  std::optional<MonitoredSession> active_;
  control::TelemetrySample latest_;
  bool has_latest_ = false;
  double last_published_t_s_ = -1.0;
  double loop_now_s_ = 0.0, unix_now_s_ = 0.0;
};

}  // namespace ankle::session
