// The clinical records the store keeps, as types: patients, saved plans, sessions (therapy or
// assessment) with their clinical notes, repetitions, safety events and assessment results.
// The store takes and returns these; their JSON (the API's documents, which are also the
// database's document columns) is one module's job (ankle/json/record_json.hpp). Header-only.
// What a session specifies (plans, assessments, a patient's limits) is in SI; what it measured
// (repetitions, safety events, assessment results) in the units it was recorded in, converted
// once when it was recorded and never back.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/control/loop_types.hpp"
#include "ankle/core/active_program.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/geometry.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/recording/active_record.hpp"
#include "ankle/recording/session_recorder.hpp"

namespace ankle::store {

using ActiveCurve = session::ActiveCurve;

namespace detail {
/// The enumerator whose name is names[enumerator], if any.
template <typename Enum, std::size_t N>
[[nodiscard]] constexpr std::optional<Enum> from_name(const std::array<std::string_view, N>& names,
                                                      std::string_view name) noexcept {
  for (std::size_t i = 0; i < N; ++i)
    if (names[i] == name) return static_cast<Enum>(i);
  return std::nullopt;
}
}  // namespace detail

/// What a session runs: a plan (therapy), a range-of-motion assessment, or an active program
/// (isometric, isokinetic, isotonic, assist_as_needed, active_rom: core::ActiveKind's order;
/// docs/training-modes.md). A new kind is a new enumerator here, its name in kSessionKindNames,
/// and the schema's CHECK on sessions.program_kind (schema 10; the older sessions.kind column
/// holds only the first two).
enum class SessionKind : std::uint8_t {
  therapy,
  assessment,
  isometric,
  isokinetic,
  isotonic,
  assist_as_needed,
  active_rom
};
inline constexpr std::array<std::string_view, 7> kSessionKindNames{
    "therapy",  "assessment",       "isometric", "isokinetic",
    "isotonic", "assist_as_needed", "active_rom"};
/// Whether a session of this kind runs an active program.
[[nodiscard]] constexpr bool is_active(SessionKind k) noexcept {
  return k >= SessionKind::isometric;
}
/// The session kind of an active program of kind `k`.
[[nodiscard]] constexpr SessionKind session_kind_of(core::ActiveKind k) noexcept {
  return static_cast<SessionKind>(static_cast<int>(SessionKind::isometric) + static_cast<int>(k));
}
[[nodiscard]] constexpr std::string_view to_string(SessionKind k) noexcept {
  return kSessionKindNames[static_cast<std::size_t>(k)];
}
[[nodiscard]] constexpr std::optional<SessionKind> session_kind_from_string(
    std::string_view name) noexcept {
  return detail::from_name<SessionKind>(kSessionKindNames, name);
}

/// A stored session's state: `created` until it starts, then the control loop's states
/// (control::SessionState, the same names), and `interrupted` when the daemon died during it.
enum class SessionState : std::uint8_t {
  created,
  idle,
  homing,
  moving_to_neutral,
  ready,
  running,
  paused,
  stopping,
  completed,
  stopped,
  aborted,
  interrupted,
};
inline constexpr std::array<std::string_view, 12> kSessionStateNames{
    "created", "idle",     "homing",    "moving_to_neutral", "ready",   "running",
    "paused",  "stopping", "completed", "stopped",           "aborted", "interrupted"};
[[nodiscard]] constexpr std::string_view to_string(SessionState s) noexcept {
  return kSessionStateNames[static_cast<std::size_t>(s)];
}
[[nodiscard]] constexpr std::optional<SessionState> session_state_from_string(
    std::string_view name) noexcept {
  return detail::from_name<SessionState>(kSessionStateNames, name);
}
/// The stored state of a loop state.
[[nodiscard]] constexpr SessionState session_state(control::SessionState s) noexcept {
  switch (s) {
    case control::SessionState::idle:
      return SessionState::idle;
    case control::SessionState::homing:
      return SessionState::homing;
    case control::SessionState::moving_to_neutral:
      return SessionState::moving_to_neutral;
    case control::SessionState::ready:
      return SessionState::ready;
    case control::SessionState::running:
      return SessionState::running;
    case control::SessionState::paused:
      return SessionState::paused;
    case control::SessionState::stopping:
      return SessionState::stopping;
    case control::SessionState::completed:
      return SessionState::completed;
    case control::SessionState::stopped:
      return SessionState::stopped;
    case control::SessionState::aborted:
      return SessionState::aborted;
  }
  return SessionState::idle;
}
/// A pseudonymised patient and the limits they narrow the device's to.
struct Patient {
  std::int64_t id = 0;    ///< assigned by the store
  std::string pseudonym;  ///< unique; the only name notifications and DDS carry
  std::string display_name;
  core::RomLimits rom;  ///< every direction set (the device's where the therapist set none)
  double force_limit_n = 0.0;
  /// The ankle treated; "unknown" for a record from before sides were kept.
  core::Side affected_side = core::Side::unknown;
};

/// Who changed a patient's limits, and how: kept with the limits after the change.
struct LimitOrigin {
  std::string username;  ///< who changed them ("" for a record migrated from before the history)
  /// "created", "edited" (PATCH), "assessment" (an assessment's result), "restored" (an earlier
  /// change gone back to), "migrated" (the limits the upgrade found)
  std::string source = "edited";
  std::optional<std::int64_t> session_id;     ///< the assessment the limits came from
  std::optional<std::int64_t> restored_from;  ///< the change gone back to
  /// The limits raised above their value before: each raise was confirmed by `username`.
  std::vector<std::string> raised;
};

/// One entry of a patient's limit history: the limits after the change, and its origin.
struct LimitChange {
  std::int64_t id = 0;
  std::int64_t patient_id = 0;
  double at = 0.0;  ///< Unix seconds
  LimitOrigin origin;
  core::RomLimits rom;
  double force_limit_n = 0.0;
};

/// The clinic's normal range of one ROM direction (editable by an admin): the angle a healthy
/// ankle reaches, drawn beside a patient's results; none where the clinic has no value.
struct NormalRange {
  core::Limit direction = core::Limit::plantarflexion;  ///< one of the six ROM directions
  std::optional<double> deg;
  std::string source;       ///< the reference it comes from
  std::string updated_by;   ///< "" for the value shipped with the software
  double updated_at = 0.0;  ///< Unix s
};

/// A patient's goal: a range (degrees) or a torque (N·m) in one direction of one ankle, by a date.
struct Goal {
  std::int64_t id = 0;
  std::int64_t patient_id = 0;
  core::Limit direction = core::Limit::plantarflexion;  ///< one of the six ROM directions
  core::Side side = core::Side::unknown;
  std::optional<double> target_deg, target_torque_nm;  ///< at least one
  std::string due_date;                                ///< YYYY-MM-DD
  std::string note;
  std::string created_by;
  double created_at = 0.0;  ///< Unix s
};

/// The first answer to a request with an Idempotency-Key, kept to answer its repeats.
struct StoredResponse {
  std::string request;  ///< what the first request asked: its body as canonical JSON
  unsigned status = 0;
  std::string body;
};

/// A plan saved for a patient.
struct PlanRecord {
  std::int64_t id = 0;
  std::int64_t patient_id = 0;
  core::PlanSpec plan;
  double created_at = 0.0;  ///< Unix s
};

/// A session's clinical record: the therapist's notes, the patient's pain (0-10) before and
/// after (empty: not asked).
struct SessionNotes {
  std::string notes;
  std::optional<int> pain_before, pain_after;
};

/// One finished repetition of a therapy session.
struct Repetition {
  session::RepetitionReport report;
  std::optional<double> ended_unix_s;  ///< absent in reports recorded before 0.1.0 had it
};

/// A safety event as stored: what the supervisor saw, in the API's units (the unit named), and
/// what it did.
struct SafetyEventRecord {
  double t_s = 0.0;                 ///< loop time
  std::string kind;                 ///< the hazard's name (safety::to_string(Hazard))
  double value = 0.0, limit = 0.0;  ///< NaN where not a finite number
  std::string unit;                 ///< of value and limit
  std::string action;               ///< safety::to_string(Action)
  std::optional<int> leg;           ///< 1..3; none: no single leg
  std::optional<int> cob_id;        ///< the CAN frame a CANopen event is about
  std::optional<std::int64_t> session_id;
};

/// One direction's result of an assessment, as recorded (rounded to 0.01).
struct AssessmentDirection {
  int sign = 1;              ///< +1 the axis's positive direction, −1 its negative
  double reached_deg = 0.0;  ///< the angle reached, a magnitude
  double resistance_nm = 0.0;
  core::AssessmentStop stop = core::AssessmentStop::range_end;
};

/// A point of a torque–angle curve, as recorded (rounded to 0.01).
struct CurvePointDeg {
  double angle_deg = 0.0;  ///< a magnitude
  double resistance_nm = 0.0;
};

/// An assessment session's result: each direction's, and the torque–angle curve of each
/// direction's way out.
struct AssessmentResult {
  core::Motion motion = core::Motion::plantarflexion_dorsiflexion;
  double torque_threshold_nm = 0.0;
  double speed_deg_s = 0.0;
  SessionState outcome = SessionState::completed;  ///< completed, stopped or aborted
  std::vector<AssessmentDirection> directions;
  std::array<std::vector<CurvePointDeg>, 2> curves;  ///< positive, negative direction
};

/// A session: what it runs (its kind's program), where it is, and its clinical record.
struct Session {
  std::int64_t id = 0;
  std::int64_t patient_id = 0;
  SessionKind kind = SessionKind::therapy;
  SessionState state = SessionState::created;
  /// The ankle the session trained or assessed (an active session's spec carries the same).
  core::Side side = core::Side::unknown;
  std::optional<core::PlanSpec> plan;              ///< a therapy session's
  std::optional<core::AssessmentSpec> assessment;  ///< an assessment session's
  std::optional<core::ActiveSpec> active;          ///< an active session's (isometric, ...)
  int cycle = 0;                                   ///< repetitions finished
  double elapsed_s = 0.0;
  double created_at = 0.0, updated_at = 0.0;   ///< Unix s
  std::string started_by;                      ///< "" before the start
  std::optional<double> started_at, ended_at;  ///< Unix s
  SessionNotes notes;
  std::string end_reason;  ///< "completed", "stop", or the hazards of an abort
  std::string stopped_by;  ///< the user whose Stop ended it
  std::optional<AssessmentResult> assessment_result;
  /// The stopped session whose remaining repetitions this one does, and the session that did
  /// this one's (the newest, if several).
  std::optional<std::int64_t> continues_session_id, continued_by_session_id;
  /// Another robot of the clinic whose session this is (its device id; read-only here,
  /// Store::clinic_assessments); "" for this robot's own.
  std::string robot;
  // Only in Store::session(id), not in the lists.
  std::vector<Repetition> repetitions;
  std::vector<SafetyEventRecord> events;
  /// An active session's contractions or strokes, in the order they ended (rounded as
  /// recorded: json::active_result).
  std::vector<core::ActiveResult> active_results;
  /// Each result's curve (session::ActiveCurveRecorder), by position; empty when none was
  /// recorded.
  std::vector<ActiveCurve> active_curves;

  /// Repetitions planned: the plan's cycles, 0 for an assessment.
  [[nodiscard]] int cycles() const noexcept { return plan ? plan->cycles : 0; }
};

}  // namespace ankle::store
