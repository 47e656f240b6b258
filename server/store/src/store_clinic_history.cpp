// A patient's history from the clinic's other robots (docs/clinic.md, "History from every
// robot"): the session summaries and assessments the records service sends with the clinic
// patient (ClinicPatient's `history`), imported on the DDS listener's thread beside the patient
// itself and replaced at each import, this robot's own sessions left out (they are here
// already). Read-only: the robot shows them labelled by the robot that made them, and its last
// assessment of a motion is the patient's, whichever robot made it.
#include <sqlite3.h>

#include <nlohmann/json.hpp>
#include <tuple>

#include "ankle/core/assessment.hpp"
#include "ankle/core/units.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/record_json.hpp"
#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using detail::Statement;
using nlohmann::json;

namespace {

std::optional<double> unix_time(const json& sample, const char* field) {
  const double t = sample.value(field, 0.0);
  return t > 0.0 ? std::optional<double>(t) : std::nullopt;
}

/// The patient's rows of `kind` from the other robots, newest first: (robot, session id, doc).
std::vector<std::tuple<std::string, std::int64_t, std::string>> history_rows(
    sqlite3* db, std::int64_t patient_id, const std::string& kind) {
  Statement q(db,
              "SELECT device_id, session_id, doc FROM clinic_history WHERE patient_id = ? AND "
              "kind = ? ORDER BY started_at DESC, rowid DESC");
  q.bind_all(patient_id, kind);
  return q.rows([](const Statement& r) {
    return std::tuple<std::string, std::int64_t, std::string>{r.text(0), r.integer(1), r.text(2)};
  });
}

}  // namespace

namespace detail {

std::string store_instance(sqlite3* db) {
  Statement q(db, "SELECT uuid FROM store_instance");
  if (!q.step()) throw StoreError("the database has no store instance");
  return q.text(0);
}

std::optional<std::int64_t> clinic_patient_here(sqlite3* db, const std::string& instance,
                                                const std::string& origin_instance,
                                                std::int64_t local_id) {
  Statement q(db, origin_instance == instance
                      ? "SELECT id FROM patients WHERE id = ?2 AND clinic_origin IS NULL "
                        "AND ?1 IS NOT NULL"
                      : "SELECT id FROM patients WHERE clinic_origin = ?1 AND "
                        "clinic_local_id = ?2");
  if (q.bind_all(origin_instance, local_id).step()) return q.integer(0);
  return std::nullopt;
}

}  // namespace detail

void Store::import_clinic_history(const std::string& origin_instance, std::int64_t local_id,
                                  const std::string& record_json) {
  const std::lock_guard lock(mutex_);
  json record;
  detail::read_stored("a clinic patient", [&] { record = json::parse(record_json); });
  if (!record.contains("history")) return;  // a records service from before the history
  const json& history = record.at("history");
  const std::string instance = detail::store_instance(db_);
  exec("BEGIN IMMEDIATE");
  try {
    if (const auto id = detail::clinic_patient_here(db_, instance, origin_instance, local_id)) {
      Statement del(db_, "DELETE FROM clinic_history WHERE patient_id = ?");
      del.bind(1, *id).run();
      Statement ins(db_,
                    "INSERT OR IGNORE INTO clinic_history(patient_id, kind, store_instance, "
                    "device_id, session_id, started_at, doc) VALUES(?, ?, ?, ?, ?, ?, ?)");
      for (const auto& [key, kind] :
           {std::pair{"sessions", "session"}, std::pair{"assessments", "assessment"}})
        for (const json& e : history.value(key, json::array())) {
          const std::string robot_instance = e.at("store_instance").get<std::string>();
          if (robot_instance == instance) continue;  // this robot's own: here already
          const json& sample = e.at("sample");
          ins.reset();
          ins.bind_all(*id, std::string(kind), robot_instance, e.at("device_id").get<std::string>(),
                       e.at("session_id").get<std::int64_t>(), unix_time(sample, "started_unix_s"),
                       sample.dump())
              .run();
        }
    }
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
}

std::vector<ClinicSession> Store::clinic_sessions(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  std::vector<ClinicSession> out;
  for (auto& [robot, session_id, doc] : history_rows(db_, patient_id, "session"))
    out.push_back({std::move(robot), session_id, std::move(doc)});
  return out;
}

std::vector<Session> Store::clinic_assessments(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  std::vector<Session> out;
  for (auto& [robot, session_id, doc] : history_rows(db_, patient_id, "assessment")) {
    json sample;
    const std::string& text = doc;  // a lambda takes no structured binding (C++20)
    detail::read_stored("a clinic assessment", [&] { sample = json::parse(text); });
    Session s;
    s.robot = std::move(robot);
    s.id = session_id;
    s.patient_id = patient_id;
    s.kind = SessionKind::assessment;
    detail::read_stored("a clinic assessment", [&] {
      s.assessment_result = ankle::json::assessment_result_from_sample(sample);
    });
    s.state = s.assessment_result->outcome;
    core::AssessmentSpec spec;
    spec.motion = s.assessment_result->motion;
    spec.speed_rad_s = core::deg_to_rad(s.assessment_result->speed_deg_s);
    spec.torque_threshold_nm = s.assessment_result->torque_threshold_nm;
    s.assessment = spec;
    ankle::json::clinical_details_from_sample(sample, s);
    s.started_by = sample.value("started_by", std::string());
    s.started_at = unix_time(sample, "started_unix_s");
    s.ended_at = unix_time(sample, "ended_unix_s");
    s.created_at = s.updated_at = s.started_at.value_or(0.0);
    s.end_reason = s.assessment_result->outcome == SessionState::completed ? "completed" : "";
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace ankle::store
