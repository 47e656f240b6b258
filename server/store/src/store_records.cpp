// The clinical record: patients and their limits, plans, sessions with their clinical
// columns, repetitions and safety events (the telemetry: store_telemetry.cpp). Documents are
// stored as the API's JSON (ankle/json/record_json.hpp), read back into records here.
#include <sqlite3.h>

#include <algorithm>
#include <limits>

#include <nlohmann/json.hpp>

#include "ankle/json/active_json.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/json/record_json.hpp"
#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using nlohmann::json;

void detail::read_stored(const std::string& what, const std::function<void()>& read) {
  try {
    read();
  } catch (const json::exception& e) {
    throw StoreError(what + ": unreadable document: " + e.what());
  } catch (const ankle::json::ApiError& e) {
    throw StoreError(what + ": unreadable document: " + e.message);
  } catch (const std::invalid_argument& e) {
    throw StoreError(what + ": unreadable document: " + e.what());
  }
}

namespace {

/// A stored document read by `read` (detail::read_stored's errors).
template <typename Read>
auto read_doc(const std::string& text, const std::string& what, Read&& read) {
  std::optional<decltype(read(json::parse(text)))> out;
  detail::read_stored(what, [&] { out.emplace(read(json::parse(text))); });
  return std::move(*out);
}

using detail::Statement;
using detail::unix_now;

}  // namespace

namespace detail {

std::string patient_doc(const Patient& p) {
  json doc = ankle::json::patient(p);
  doc.erase("id");
  return doc.dump();
}

Patient read_patient(std::int64_t id, const std::string& text) {
  Patient p = read_doc(text, "patient " + std::to_string(id), ankle::json::patient_from_doc);
  p.id = id;
  return p;
}

}  // namespace detail

using detail::patient_doc;
using detail::read_patient;

Patient Store::add_patient(const Patient& patient, const LimitOrigin& origin) {
  const std::lock_guard lock(mutex_);
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ?");
    if (q.bind(1, patient.pseudonym).step())
      throw StoreError("pseudonym '" + patient.pseudonym + "' is already taken");
  }
  exec("BEGIN");
  try {
    Statement ins(db_, "INSERT INTO patients(pseudonym, doc, created_at) VALUES(?,?,?)");
    ins.bind_all(patient.pseudonym, patient_doc(patient), unix_now()).run();
    Patient out = patient;
    out.id = sqlite3_last_insert_rowid(db_);
    detail::insert_limit_change(db_, out, origin);
    detail::record_patient_change(db_, out.id, origin.username);
    exec("COMMIT");
    return out;
  } catch (...) {
    rollback();
    throw;
  }
}

std::optional<Patient> Store::patient(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT doc FROM patients WHERE id = ?");
  if (!q.bind(1, id).step()) return std::nullopt;
  return read_patient(id, q.text(0));
}

std::vector<Patient> Store::patients() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc FROM patients ORDER BY id");
  std::vector<Patient> out;
  while (q.step())
    out.push_back(read_patient(q.integer(0), q.text(1)));
  return out;
}

std::optional<Patient> Store::update_patient(std::int64_t id, const Patient& patient,
                                             const std::optional<LimitOrigin>& limits_changed) {
  const std::lock_guard lock(mutex_);
  {
    // An unknown patient is "nothing", whatever the record says.
    Statement known(db_, "SELECT 1 FROM patients WHERE id = ?");
    if (!known.bind(1, id).step()) return std::nullopt;
  }
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ? AND id <> ?");
    if (q.bind_all(patient.pseudonym, id).step())
      throw StoreError("pseudonym '" + patient.pseudonym + "' is already taken");
  }
  exec("BEGIN");
  try {
    Statement up(db_, "UPDATE patients SET pseudonym = ?, doc = ? WHERE id = ?");
    up.bind_all(patient.pseudonym, patient_doc(patient), id).run();
    Patient out = patient;
    out.id = id;
    if (limits_changed) detail::insert_limit_change(db_, out, *limits_changed);
    detail::record_patient_change(db_, id, limits_changed ? limits_changed->username : "");
    exec("COMMIT");
    return out;
  } catch (...) {
    rollback();
    throw;
  }
}

PlanRecord Store::add_plan(std::int64_t patient_id, const core::PlanSpec& plan) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO plans(patient_id, doc, created_at) VALUES(?,?,?)");
  const double now = unix_now();
  ins.bind_all(patient_id, ankle::json::plan_spec(plan).dump(), now).run();
  return {sqlite3_last_insert_rowid(db_), patient_id, plan, now};
}

std::vector<PlanRecord> Store::plans(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc, created_at FROM plans WHERE patient_id = ? ORDER BY id DESC");
  q.bind(1, patient_id);
  std::vector<PlanRecord> out;
  while (q.step()) {
    const std::int64_t id = q.integer(0);
    out.push_back({id, patient_id,
                   read_doc(q.text(1), "plan " + std::to_string(id), ankle::json::plan_from_json),
                   q.real(2)});
  }
  return out;
}

std::int64_t detail::insert_session(sqlite3* db, std::int64_t patient_id,
                                    const std::string& program, SessionKind kind, core::Side side,
                                    std::optional<std::int64_t> continues) {
  const double now = unix_now();
  Statement ins(db,
                "INSERT INTO sessions(patient_id, plan, kind, program_kind, state, created_at, "
                "updated_at, side, continues_session_id) VALUES(?,?,?,?,'created',?,?,?,?)");
  if (continues) {
    ins.bind(8, *continues);
  } else {
    ins.bind_null(8);
  }
  // sessions.kind (schema 4) holds therapy or assessment only: an active session is
  // "therapy" there, its kind in program_kind.
  const SessionKind legacy = kind == SessionKind::assessment ? kind : SessionKind::therapy;
  // A savepoint: the session and its outbox record in one transaction, the caller's if any.
  Statement(db, "SAVEPOINT insert_session").run();
  try {
    ins.bind_all(patient_id, program, std::string(to_string(legacy)), std::string(to_string(kind)),
                 now, now, std::string(core::to_string(side)))
        .run();
    const std::int64_t id = sqlite3_last_insert_rowid(db);
    record_session_notes(db, id);
    Statement(db, "RELEASE insert_session").run();
    return id;
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK TO insert_session; RELEASE insert_session", nullptr, nullptr,
                 nullptr);
    throw;
  }
}

using detail::insert_session;

std::int64_t Store::add_session(std::int64_t patient_id, const core::PlanSpec& plan,
                                core::Side side, std::optional<std::int64_t> continues) {
  const std::lock_guard lock(mutex_);
  return insert_session(db_, patient_id, ankle::json::plan_spec(plan).dump(), SessionKind::therapy,
                        side, continues);
}

std::int64_t Store::add_session(std::int64_t patient_id, const core::ActiveSpec& active) {
  const std::lock_guard lock(mutex_);
  return insert_session(db_, patient_id, ankle::json::active_spec(active).dump(),
                        session_kind_of(active.kind), active.side);
}

std::int64_t Store::add_session(std::int64_t patient_id, const core::AssessmentSpec& assessment,
                                core::Side side) {
  const std::lock_guard lock(mutex_);
  return insert_session(db_, patient_id, ankle::json::assessment_spec(assessment).dump(),
                        SessionKind::assessment, side);
}

namespace {

// The columns of a session row, in session_row()'s order.
constexpr const char* kSessionColumns =
    "SELECT s.id, s.patient_id, s.plan, s.state, s.cycle, s.elapsed_s, s.created_at, "
    "s.updated_at, s.started_by, s.started_at, s.ended_at, s.notes, s.pain_before, "
    "s.pain_after, s.end_reason, s.stopped_by, s.program_kind, a.doc, s.side, "
    "s.continues_session_id, (SELECT MAX(c.id) FROM sessions c WHERE c.continues_session_id = "
    "s.id) FROM sessions s LEFT JOIN assessments a ON a.session_id = s.id ";

Session session_row(const Statement& q) {
  Session s;
  s.id = q.integer(0);
  const std::string what = "session " + std::to_string(s.id);
  const auto kind = session_kind_from_string(q.text(16));
  const auto state = session_state_from_string(q.text(3));
  if (!kind || !state) throw StoreError(what + ": unknown kind or state");
  s.patient_id = q.integer(1);
  s.kind = *kind;
  s.state = *state;
  if (s.kind == SessionKind::assessment) {
    s.assessment = read_doc(q.text(2), what, ankle::json::assessment_from_json);
    if (!q.is_null(17))
      s.assessment_result = read_doc(q.text(17), what, ankle::json::assessment_result_from_doc);
  } else if (is_active(s.kind)) {
    s.active = read_doc(q.text(2), what, ankle::json::active_from_json);
  } else {
    s.plan = read_doc(q.text(2), what, ankle::json::plan_from_json);
  }
  s.cycle = static_cast<int>(q.integer(4));
  s.elapsed_s = q.real(5);
  s.created_at = q.real(6);
  s.updated_at = q.real(7);
  s.started_by = q.text(8);
  s.started_at = q.optional_real(9);
  s.ended_at = q.optional_real(10);
  s.notes = {q.text(11), q.optional_int(12), q.optional_int(13)};
  s.end_reason = q.text(14);
  s.stopped_by = q.text(15);
  const auto side = core::side_from_string(q.text(18));
  if (!side) throw StoreError(what + ": unknown side");
  s.side = *side;
  if (s.active) s.active->side = s.side;  // PATCH may have corrected it since the creation
  if (!q.is_null(19)) s.continues_session_id = q.integer(19);
  if (!q.is_null(20)) s.continued_by_session_id = q.integer(20);
  return s;
}

/// The sessions `tail` (WHERE and ORDER BY) selects, its one parameter `patient_id` if any.
std::vector<Session> sessions_where(sqlite3* db, const char* tail,
                                    std::optional<std::int64_t> patient_id) {
  const std::string sql = std::string(kSessionColumns) + tail;
  Statement q(db, sql.c_str());
  if (patient_id) q.bind(1, *patient_id);
  std::vector<Session> out;
  while (q.step())
    out.push_back(session_row(q));
  return out;
}

}  // namespace

std::optional<Session> Store::session(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  Session s;
  {
    const std::string sql = std::string(kSessionColumns) + "WHERE s.id = ?";
    Statement q(db_, sql.c_str());
    if (!q.bind(1, id).step()) return std::nullopt;
    s = session_row(q);
  }
  const std::string what = "session " + std::to_string(id);
  {
    Statement q(db_, "SELECT doc FROM repetitions WHERE session_id = ? ORDER BY idx");
    q.bind(1, id);
    while (q.step())
      s.repetitions.push_back(read_doc(q.text(0), what, ankle::json::repetition_from_doc));
  }
  {
    Statement q(db_, "SELECT doc FROM safety_events WHERE session_id = ? ORDER BY id");
    q.bind(1, id);
    while (q.step())
      s.events.push_back(read_doc(q.text(0), what, ankle::json::safety_event_from_doc));
  }
  {
    Statement q(db_, "SELECT doc, curve FROM active_results WHERE session_id = ? ORDER BY idx");
    q.bind(1, id);
    while (q.step()) {
      s.active_results.push_back(read_doc(q.text(0), what, ankle::json::active_result_from_doc));
      s.active_curves.push_back(
          q.is_null(1) ? ActiveCurve{}
                       : read_doc(q.text(1), what, ankle::json::active_curve_from_doc));
    }
  }
  return s;
}

std::vector<Session> Store::sessions(std::optional<std::int64_t> patient_id) {
  const std::lock_guard lock(mutex_);
  return sessions_where(
      db_, patient_id ? "WHERE s.patient_id = ? ORDER BY s.id DESC" : "ORDER BY s.id DESC",
      patient_id);
}

std::vector<Session> Store::assessments(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  return sessions_where(db_, "WHERE s.patient_id = ? AND a.doc IS NOT NULL ORDER BY s.id DESC",
                        patient_id);
}

void Store::add_active_result(std::int64_t session_id, const core::ActiveResult& result) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_,
                "INSERT INTO active_results(session_id, idx, doc) SELECT ?, COUNT(*), ? "
                "FROM active_results WHERE session_id = ?");
  ins.bind_all(session_id, ankle::json::active_result(result).dump(), session_id).run();
}

void Store::set_active_curve(std::int64_t session_id, int result_idx, const ActiveCurve& curve) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE active_results SET curve = ? WHERE session_id = ? AND idx = ?");
  up.bind_all(ankle::json::active_curve(curve).dump(), session_id, result_idx).run();
}

void Store::set_assessment_result(std::int64_t session_id, const AssessmentResult& result) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_,
                "INSERT OR REPLACE INTO assessments(session_id, patient_id, doc, at) "
                "SELECT id, patient_id, ?, ? FROM sessions WHERE id = ?");
  ins.bind_all(ankle::json::assessment_result(result).dump(), unix_now(), session_id).run();
}

void Store::set_session_notes(std::int64_t id, const SessionNotes& notes) {
  const std::lock_guard lock(mutex_);
  in_transaction([&] {
    Statement up(db_,
                 "UPDATE sessions SET notes = ?, pain_before = ?, pain_after = ?, updated_at = ? "
                 "WHERE id = ?");
    up.bind_all(notes.notes, notes.pain_before, notes.pain_after, unix_now(), id).run();
    detail::record_session_notes(db_, id);
  });
}

void Store::set_session_side(std::int64_t id, core::Side side) {
  const std::lock_guard lock(mutex_);
  in_transaction([&] {
    Statement up(db_, "UPDATE sessions SET side = ?, updated_at = ? WHERE id = ?");
    up.bind_all(std::string(core::to_string(side)), unix_now(), id).run();
    detail::record_session_notes(db_, id);
  });
}

void Store::set_session_end_reason(std::int64_t id, const std::string& end_reason) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET end_reason = ? WHERE id = ?");
  up.bind_all(end_reason, id).run();
}

void Store::set_session_stopped_by(std::int64_t id, const std::string& user) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET stopped_by = ? WHERE id = ?");
  up.bind_all(user, id).run();
}

void Store::set_session_started(std::int64_t id, const std::string& started_by,
                                double started_unix_s) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET started_by = ?, started_at = ? WHERE id = ?");
  up.bind_all(started_by, started_unix_s, id).run();
}

void Store::set_session_state(std::int64_t id, control::SessionState state, double elapsed_s,
                              int cycle, std::optional<double> at_unix_s) {
  const std::lock_guard lock(mutex_);
  const bool ended = control::is_terminal(state);
  Statement up(db_,
               ended ? "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ?, "
                       "ended_at = ? WHERE id = ?"
                     : "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ? "
                       "WHERE id = ?");
  const double now = at_unix_s.value_or(unix_now());
  up.bind_all(std::string(to_string(session_state(state))), elapsed_s,
              static_cast<std::int64_t>(cycle), now);
  if (ended) up.bind(5, now);
  up.bind(ended ? 6 : 5, id).run();
}

void Store::add_repetition(std::int64_t session_id, const Repetition& repetition) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT OR REPLACE INTO repetitions(session_id, idx, doc) VALUES(?,?,?)");
  ins.bind_all(session_id, static_cast<std::int64_t>(repetition.report.index),
               ankle::json::repetition(repetition).dump())
      .run();
}

void Store::add_safety_event(const SafetyEventRecord& event) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO safety_events(session_id, doc, at) VALUES(?,?,?)");
  if (event.session_id) {
    ins.bind(1, *event.session_id);
  } else {
    ins.bind_null(1);
  }
  ins.bind(2, ankle::json::safety_event(event).dump()).bind(3, unix_now()).run();
}

std::vector<SafetyEventRecord> Store::safety_events(std::optional<std::int64_t> session_id,
                                                    int limit) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, session_id
                       ? "SELECT id, doc FROM safety_events WHERE session_id = ? ORDER BY id DESC "
                         "LIMIT ?"
                       : "SELECT id, doc FROM safety_events ORDER BY id DESC LIMIT ?");
  int i = 1;
  if (session_id) q.bind(i++, *session_id);
  q.bind(i, static_cast<std::int64_t>(limit));
  std::vector<SafetyEventRecord> out;
  while (q.step())
    out.push_back(read_doc(q.text(1), "safety event " + std::to_string(q.integer(0)),
                           ankle::json::safety_event_from_doc));
  return out;
}

int Store::mark_interrupted() {
  const std::lock_guard lock(mutex_);
  // 'homing' is the move to neutral's name in rows written before it was renamed.
  Statement up(
      db_,
      "UPDATE sessions SET state = 'interrupted', updated_at = ?1, ended_at = ?1 "
      "WHERE state IN ('homing','moving_to_neutral','ready','running','paused','stopping')");
  up.bind(1, unix_now()).run();
  return sqlite3_changes(db_);
}

}  // namespace ankle::store
