// A session's side, notes and pain into its row (session_notes.hpp), made in SQL from the
// record's JSON, as the writer's other rows are (records_writer.cpp).
#include "session_notes.hpp"

#include <pqxx/result>
#include <string>

namespace ankle::clinic {

void prepare_session_notes(pqxx::connection& connection) {
  connection.prepare(
      "session_notes",
      "UPDATE sessions SET side = s->>'side', notes = s->>'notes', "
      "pain_before = (s->>'pain_before')::integer, pain_after = (s->>'pain_after')::integer, "
      "notes_seq = $3, notes_sample = s FROM (SELECT $2::jsonb AS s) AS x "
      "WHERE device = $1 AND session_id = (s->>'session_id')::bigint AND "
      "(notes_seq IS NULL OR notes_seq < $3) RETURNING EXISTS (SELECT 1 FROM session_summaries "
      "m WHERE m.device = $1 AND m.session_id = sessions.session_id) OR EXISTS (SELECT 1 FROM "
      "assessments a WHERE a.device = $1 AND a.session_id = sessions.session_id)");
}

WriteResult write_session_notes(pqxx::work& w, std::int64_t device, std::int64_t seq,
                                const nlohmann::json& sample) {
  // The session's pseudonym is its first sample's (a later rename of the patient on the robot
  // names them anew in this record, and changes nothing of the session's).
  w.exec_prepared("session", device, sample.at("session_id").get<std::int64_t>(),
                  sample.at("patient_pseudonym").get<std::string>());
  const pqxx::result kept = w.exec_prepared("session_notes", device, sample.dump(), seq);
  if (kept.empty()) return WriteResult::duplicate;
  // Only a session in a patient's history (its summary or assessment is here) changes what the
  // robots are sent: the record made at a session's creation republishes nothing.
  return kept[0][0].as<bool>() ? WriteResult::inserted : WriteResult::updated;
}

}  // namespace ankle::clinic
