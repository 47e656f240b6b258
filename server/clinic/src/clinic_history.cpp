// A clinic patient's history from every robot, for the robots (clinic_history.hpp).
#include "clinic_history.hpp"

#include "session_notes.hpp"

#include "ankle/dds/dds.hpp"

#include <nlohmann/json.hpp>
#include <pqxx/result>
#include <pqxx/transaction>

namespace ankle::clinic {

namespace {

// One entry per row: the robot (its store instance, so that each robot leaves out its own), the
// session and its sample, newest first. The curves weigh most: the newest assessment of each
// motion keeps them, as the robot takes the passive torque curve from that one only. Each
// sample carries its session's side, notes and pain besides (clinical_details, records schema 7).
constexpr const char* kHistorySql = R"sql(
SELECT jsonb_build_object(
  'sessions', coalesce((SELECT jsonb_agg(e ORDER BY at DESC NULLS LAST, n DESC) FROM (
    SELECT jsonb_build_object('store_instance', d.store_instance::text, 'device_id', d.device_id,
                              'session_id', s.session_id,
                              'sample', s.sample || clinical_details(s.device, s.session_id)) AS e,
           s.started_at AS at, s.session_id AS n
    FROM session_summaries s JOIN devices d ON d.id = s.device WHERE s.patient_pseudonym = $1
    ORDER BY s.started_at DESC NULLS LAST, s.session_id DESC LIMIT $2) AS x), '[]'::jsonb),
  'assessments', coalesce((SELECT jsonb_agg(e ORDER BY at DESC NULLS LAST, n DESC) FROM (
    SELECT jsonb_build_object('store_instance', d.store_instance::text, 'device_id', d.device_id,
                              'session_id', a.session_id,
                              'sample', CASE WHEN row_number() OVER (PARTITION BY
                                  a.sample->>'motion' ORDER BY a.started_at DESC NULLS LAST,
                                  a.session_id DESC) = 1 THEN a.sample ELSE a.sample - 'curves' END
                                  || clinical_details(a.device, a.session_id)) AS e,
           a.started_at AS at, a.session_id AS n
    FROM assessments a JOIN devices d ON d.id = a.device WHERE a.patient_pseudonym = $1
    ORDER BY a.started_at DESC NULLS LAST, a.session_id DESC LIMIT $3) AS y), '[]'::jsonb))::text
)sql";

}  // namespace

std::string with_history(pqxx::connection& connection, const std::string& pseudonym,
                         const std::string& record_json) {
  pqxx::read_transaction t(connection);
  const pqxx::result rows =
      t.exec_params(kHistorySql, pseudonym, kHistorySessions, kHistoryAssessments);
  return fit_history(nlohmann::json::parse(record_json), nlohmann::json::parse(rows[0][0].c_str()),
                     dds::kMaxSampleTextBytes);
}

std::string fit_history(nlohmann::json record, const nlohmann::json& history,
                        std::size_t max_bytes) {
  nlohmann::json sessions = history.value("sessions", nlohmann::json::array());
  nlohmann::json assessments = history.value("assessments", nlohmann::json::array());
  const std::size_t total_sessions = sessions.size(), total_assessments = assessments.size();
  // The record with an empty history whose counts are as long as they can be: each entry kept
  // then adds its own text and a comma.
  record["history"] = {
      {"sessions", nlohmann::json::array()},
      {"assessments", nlohmann::json::array()},
      {"omitted", {{"sessions", total_sessions}, {"assessments", total_assessments}}}};
  std::size_t size = record.dump().size();
  const auto started = [](const nlohmann::json& e) {
    const nlohmann::json& s = e.value("sample", nlohmann::json::object());
    const auto t = s.find("started_unix_s");
    return t != s.end() && t->is_number() ? t->get<double>() : 0.0;
  };
  std::size_t kept_sessions = 0, kept_assessments = 0;
  while (kept_sessions < total_sessions || kept_assessments < total_assessments) {
    const bool session =
        kept_assessments == total_assessments ||
        (kept_sessions < total_sessions &&
         started(sessions[kept_sessions]) >= started(assessments[kept_assessments]));
    const nlohmann::json& next = session ? sessions[kept_sessions] : assessments[kept_assessments];
    const std::size_t grows = next.dump().size() + 1;
    if (size + grows > max_bytes) break;
    size += grows;
    ++(session ? kept_sessions : kept_assessments);
  }
  sessions.erase(sessions.begin() + static_cast<std::ptrdiff_t>(kept_sessions), sessions.end());
  assessments.erase(assessments.begin() + static_cast<std::ptrdiff_t>(kept_assessments),
                    assessments.end());
  record["history"] = {{"sessions", std::move(sessions)},
                       {"assessments", std::move(assessments)},
                       {"omitted",
                        {{"sessions", total_sessions - kept_sessions},
                         {"assessments", total_assessments - kept_assessments}}}};
  return record.dump();
}

std::vector<std::pair<std::string, std::int64_t>> clinic_ids_of(pqxx::connection& connection,
                                                                const std::string& pseudonym) {
  pqxx::read_transaction t(connection);
  std::vector<std::pair<std::string, std::int64_t>> ids;
  for (const auto& row : t.exec_params("SELECT origin_instance::text, local_id FROM "
                                       "clinic_patients WHERE pseudonym = $1 ORDER BY id",
                                       pseudonym))
    ids.emplace_back(row[0].c_str(), row[1].as<std::int64_t>());
  return ids;
}

std::string history_pseudonym(const std::string& record_topic,
                              const std::string& record_sample_json) {
  if (record_topic != "ankle_rehab_SessionSummary" && record_topic != "ankle_rehab_Assessment" &&
      record_topic != kSessionNotesTopic)
    return "";
  const nlohmann::json sample = nlohmann::json::parse(record_sample_json, nullptr, false);
  if (!sample.is_object()) return "";
  return sample.value("patient_pseudonym", std::string());
}

}  // namespace ankle::clinic
