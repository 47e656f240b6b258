// The clinical record: patients and their limits, plans, sessions with their clinical
// columns, repetitions, safety events and the recorded telemetry.
#include <sqlite3.h>

#include <algorithm>
#include <limits>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {
namespace {

using detail::Statement;
using detail::unix_now;

nlohmann::json parse_doc(const std::string& text) {
  return nlohmann::json::parse(text);
}

// What a clinic records with a session: the columns notes, pain_before,
// pain_after, end_reason and stopped_by, selected from `first` on.
template <typename Query>
void add_clinical_columns(nlohmann::json& s, const Query& q, int first) {
  auto optional_int = [&](int col) {
    return q.is_null(col) ? nlohmann::json() : nlohmann::json(q.integer(col));
  };
  s["notes"] = q.text(first);
  s["pain_before"] = optional_int(first + 1);
  s["pain_after"] = optional_int(first + 2);
  s["end_reason"] = q.text(first + 3);
  s["stopped_by"] = q.text(first + 4);
}

}  // namespace

nlohmann::json Store::add_patient(const nlohmann::json& patient) {
  const std::lock_guard lock(mutex_);
  const std::string pseudonym = patient.at("pseudonym").get<std::string>();
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ?");
    if (q.bind(1, pseudonym).step())
      throw StoreError("pseudonym '" + pseudonym + "' is already taken");
  }
  Statement ins(db_, "INSERT INTO patients(pseudonym, doc, created_at) VALUES(?,?,?)");
  ins.bind(1, pseudonym).bind(2, patient.dump()).bind(3, unix_now()).run();
  nlohmann::json out = patient;
  out["id"] = sqlite3_last_insert_rowid(db_);
  return out;
}

std::optional<nlohmann::json> Store::patient(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT doc FROM patients WHERE id = ?");
  if (!q.bind(1, id).step()) return std::nullopt;
  nlohmann::json doc = parse_doc(q.text(0));
  doc["id"] = id;
  return doc;
}

nlohmann::json Store::patients() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc FROM patients ORDER BY id");
  nlohmann::json out = nlohmann::json::array();
  while (q.step()) {
    nlohmann::json doc = parse_doc(q.text(1));
    doc["id"] = q.integer(0);
    out.push_back(std::move(doc));
  }
  return out;
}

std::optional<nlohmann::json> Store::update_patient(std::int64_t id,
                                                    const nlohmann::json& patient) {
  const std::lock_guard lock(mutex_);
  const std::string pseudonym = patient.at("pseudonym").get<std::string>();
  {
    // An unknown patient is "nothing", whatever the document says.
    Statement known(db_, "SELECT 1 FROM patients WHERE id = ?");
    if (!known.bind(1, id).step()) return std::nullopt;
  }
  {
    Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ? AND id <> ?");
    if (q.bind(1, pseudonym).bind(2, id).step())
      throw StoreError("pseudonym '" + pseudonym + "' is already taken");
  }
  nlohmann::json doc = patient;
  doc.erase("id");
  Statement up(db_, "UPDATE patients SET pseudonym = ?, doc = ? WHERE id = ?");
  up.bind(1, pseudonym).bind(2, doc.dump()).bind(3, id).run();
  if (sqlite3_changes(db_) == 0) return std::nullopt;
  doc["id"] = id;
  return doc;
}

nlohmann::json Store::add_plan(std::int64_t patient_id, const nlohmann::json& plan) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO plans(patient_id, doc, created_at) VALUES(?,?,?)");
  const double now = unix_now();
  ins.bind(1, patient_id).bind(2, plan.dump()).bind(3, now).run();
  return {{"id", sqlite3_last_insert_rowid(db_)},
          {"patient_id", patient_id},
          {"plan", plan},
          {"created_at", now}};
}

nlohmann::json Store::plans(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT id, doc, created_at FROM plans WHERE patient_id = ? ORDER BY id DESC");
  q.bind(1, patient_id);
  nlohmann::json out = nlohmann::json::array();
  while (q.step())
    out.push_back({{"id", q.integer(0)},
                   {"patient_id", patient_id},
                   {"plan", parse_doc(q.text(1))},
                   {"created_at", q.real(2)}});
  return out;
}

nlohmann::json Store::add_session(std::int64_t patient_id, const nlohmann::json& program,
                                  SessionKind kind) {
  const std::lock_guard lock(mutex_);
  const double now = unix_now();
  Statement ins(db_,
                "INSERT INTO sessions(patient_id, plan, kind, state, created_at, updated_at) "
                "VALUES(?,?,?,'created',?,?)");
  ins.bind(1, patient_id)
      .bind(2, program.dump())
      .bind(3, std::string(to_string(kind)))
      .bind(4, now)
      .bind(5, now)
      .run();
  nlohmann::json out = {{"id", sqlite3_last_insert_rowid(db_)},
                        {"patient_id", patient_id},
                        {"kind", to_string(kind)},
                        {"state", "created"},
                        {"created_at", now}};
  out[kind == SessionKind::assessment ? "assessment" : "plan"] = program;
  return out;
}

namespace {

// The columns of a session row, in session_row()'s order.
constexpr const char* kSessionColumns =
    "SELECT s.id, s.patient_id, s.plan, s.state, s.cycle, s.elapsed_s, s.created_at, "
    "s.updated_at, s.started_by, s.started_at, s.ended_at, s.notes, s.pain_before, "
    "s.pain_after, s.end_reason, s.stopped_by, s.kind, a.doc FROM sessions s "
    "LEFT JOIN assessments a ON a.session_id = s.id ";

nlohmann::json session_row(const Statement& q) {
  const auto optional_real = [&](int col) {
    return q.is_null(col) ? nlohmann::json() : nlohmann::json(q.real(col));
  };
  const nlohmann::json program = parse_doc(q.text(2));
  const bool assessment = q.text(16) == "assessment";
  nlohmann::json s = {{"id", q.integer(0)},
                      {"patient_id", q.integer(1)},
                      {"kind", q.text(16)},
                      {"state", q.text(3)},
                      {"progress",
                       {{"cycle", q.integer(4)},
                        {"cycles", assessment ? 0 : program.value("cycles", 1)},
                        {"elapsed_s", q.real(5)}}},
                      {"created_at", q.real(6)},
                      {"updated_at", q.real(7)},
                      {"started_by", q.text(8)},
                      {"started_at", optional_real(9)},
                      {"ended_at", optional_real(10)}};
  s[assessment ? "assessment" : "plan"] = program;
  if (assessment) s["assessment_result"] = q.is_null(17) ? nlohmann::json() : parse_doc(q.text(17));
  add_clinical_columns(s, q, 11);
  return s;
}

}  // namespace

std::optional<nlohmann::json> Store::session(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  nlohmann::json s;
  {
    const std::string sql = std::string(kSessionColumns) + "WHERE s.id = ?";
    Statement q(db_, sql.c_str());
    if (!q.bind(1, id).step()) return std::nullopt;
    s = session_row(q);
  }
  nlohmann::json reps = nlohmann::json::array();
  {
    Statement q(db_, "SELECT doc FROM repetitions WHERE session_id = ? ORDER BY idx");
    q.bind(1, id);
    while (q.step())
      reps.push_back(parse_doc(q.text(0)));
  }
  nlohmann::json events = nlohmann::json::array();
  {
    Statement q(db_, "SELECT doc FROM safety_events WHERE session_id = ? ORDER BY id");
    q.bind(1, id);
    while (q.step())
      events.push_back(parse_doc(q.text(0)));
  }
  s["repetitions"] = std::move(reps);
  s["events"] = std::move(events);
  return s;
}

nlohmann::json Store::sessions(std::optional<std::int64_t> patient_id) {
  const std::lock_guard lock(mutex_);
  const std::string sql =
      std::string(kSessionColumns) +
      (patient_id ? "WHERE s.patient_id = ? ORDER BY s.id DESC" : "ORDER BY s.id DESC");
  Statement q(db_, sql.c_str());
  if (patient_id) q.bind(1, *patient_id);
  nlohmann::json out = nlohmann::json::array();
  while (q.step()) {
    out.push_back(session_row(q));
    out.back().erase("updated_at");
  }
  return out;
}

void Store::set_assessment_result(std::int64_t session_id, const nlohmann::json& result) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_,
                "INSERT OR REPLACE INTO assessments(session_id, patient_id, doc, at) "
                "SELECT id, patient_id, ?, ? FROM sessions WHERE id = ?");
  ins.bind(1, result.dump()).bind(2, unix_now()).bind(3, session_id).run();
}

nlohmann::json Store::assessments(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  const std::string sql = std::string(kSessionColumns) +
                          "WHERE s.patient_id = ? AND a.doc IS NOT NULL ORDER BY s.id DESC";
  Statement q(db_, sql.c_str());
  q.bind(1, patient_id);
  nlohmann::json out = nlohmann::json::array();
  while (q.step()) {
    out.push_back(session_row(q));
    out.back().erase("updated_at");
  }
  return out;
}

void Store::set_session_notes(std::int64_t id, const std::string& notes,
                              std::optional<int> pain_before, std::optional<int> pain_after) {
  const std::lock_guard lock(mutex_);
  Statement up(db_,
               "UPDATE sessions SET notes = ?, pain_before = ?, pain_after = ?, updated_at = ? "
               "WHERE id = ?");
  up.bind(1, notes);
  if (pain_before) {
    up.bind(2, static_cast<std::int64_t>(*pain_before));
  } else {
    up.bind_null(2);
  }
  if (pain_after) {
    up.bind(3, static_cast<std::int64_t>(*pain_after));
  } else {
    up.bind_null(3);
  }
  up.bind(4, unix_now()).bind(5, id).run();
}

void Store::set_session_end_reason(std::int64_t id, const std::string& end_reason) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET end_reason = ? WHERE id = ?");
  up.bind(1, end_reason).bind(2, id).run();
}

void Store::set_session_stopped_by(std::int64_t id, const std::string& user) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET stopped_by = ? WHERE id = ?");
  up.bind(1, user).bind(2, id).run();
}

void Store::set_session_started(std::int64_t id, const std::string& started_by,
                                double started_unix_s) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE sessions SET started_by = ?, started_at = ? WHERE id = ?");
  up.bind(1, started_by).bind(2, started_unix_s).bind(3, id).run();
}

void Store::set_session_state(std::int64_t id, const std::string& state, double elapsed_s,
                              int cycle, std::optional<double> at_unix_s) {
  const std::lock_guard lock(mutex_);
  const bool ended =
      state == "completed" || state == "stopped" || state == "aborted" || state == "interrupted";
  Statement up(db_,
               ended ? "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ?, "
                       "ended_at = ? WHERE id = ?"
                     : "UPDATE sessions SET state = ?, elapsed_s = ?, cycle = ?, updated_at = ? "
                       "WHERE id = ?");
  const double now = at_unix_s.value_or(unix_now());
  up.bind(1, state).bind(2, elapsed_s).bind(3, static_cast<std::int64_t>(cycle)).bind(4, now);
  if (ended) up.bind(5, now);
  up.bind(ended ? 6 : 5, id).run();
}

void Store::add_repetition(std::int64_t session_id, int index, const nlohmann::json& report) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT OR REPLACE INTO repetitions(session_id, idx, doc) VALUES(?,?,?)");
  ins.bind(1, session_id).bind(2, static_cast<std::int64_t>(index)).bind(3, report.dump()).run();
}

void Store::add_safety_event(std::optional<std::int64_t> session_id, const nlohmann::json& event) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_, "INSERT INTO safety_events(session_id, doc, at) VALUES(?,?,?)");
  if (session_id) {
    ins.bind(1, *session_id);
  } else {
    ins.bind_null(1);
  }
  ins.bind(2, event.dump()).bind(3, unix_now()).run();
}

nlohmann::json Store::safety_events(std::optional<std::int64_t> session_id, int limit) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              session_id
                  ? "SELECT doc FROM safety_events WHERE session_id = ? ORDER BY id DESC LIMIT ?"
                  : "SELECT doc FROM safety_events ORDER BY id DESC LIMIT ?");
  int i = 1;
  if (session_id) q.bind(i++, *session_id);
  q.bind(i, static_cast<std::int64_t>(limit));
  nlohmann::json out = nlohmann::json::array();
  while (q.step())
    out.push_back(parse_doc(q.text(0)));
  return out;
}

void Store::add_telemetry(std::int64_t session_id, const std::vector<TelemetryRow>& rows) {
  if (rows.empty()) return;
  const std::lock_guard lock(mutex_);
  exec("BEGIN");
  try {
    Statement ins(db_,
                  "INSERT INTO telemetry(session_id, t_s, planned_deg, measured_deg, d1_mm, d2_mm, "
                  "d3_mm, f1_n, f2_n, f3_n, state) VALUES(?,?,?,?,?,?,?,?,?,?,?)");
    for (const TelemetryRow& r : rows) {
      ins.reset();
      ins.bind(1, session_id).bind(2, r.t_s).bind(3, r.planned_deg).bind(4, r.measured_deg);
      for (int i = 0; i < 3; ++i) {
        ins.bind(5 + i, r.d_mm[i]);
        ins.bind(8 + i, r.f_n[i]);
      }
      ins.bind(11, r.state).run();
    }
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
}

std::vector<TelemetryRow> Store::telemetry(std::int64_t session_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT t_s, planned_deg, measured_deg, d1_mm, d2_mm, d3_mm, f1_n, f2_n, f3_n, state "
              "FROM telemetry WHERE session_id = ? ORDER BY t_s");
  q.bind(1, session_id);
  std::vector<TelemetryRow> out;
  while (q.step()) {
    TelemetryRow r;
    r.t_s = q.real(0);
    r.planned_deg = q.real(1);
    r.measured_deg = q.real(2);
    for (int i = 0; i < 3; ++i) {
      r.d_mm[i] = q.real(3 + i);
      r.f_n[i] = q.real(6 + i);
    }
    r.state = q.text(9);
    out.push_back(std::move(r));
  }
  return out;
}

int Store::mark_interrupted() {
  const std::lock_guard lock(mutex_);
  Statement up(db_,
               "UPDATE sessions SET state = 'interrupted', updated_at = ?1, ended_at = ?1 "
               "WHERE state IN ('homing','ready','running','paused','stopping')");
  up.bind(1, unix_now()).run();
  return sqlite3_changes(db_);
}

}  // namespace ankle::store
