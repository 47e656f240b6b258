// A robot's patient change into the records database (clinic_patients.hpp).
#include "clinic_patients.hpp"

#include <iostream>
#include <optional>
#include <pqxx/result>
#include <pqxx/transaction>
#include <string>

#include "ankle/clinic/patient_merge.hpp"

namespace ankle::clinic {

void prepare_patient_changes(pqxx::connection& connection) {
  connection.prepare("patient_change_seen",
                     "SELECT sample = $3::jsonb, sample::text FROM clinic_patient_changes "
                     "WHERE device = $1 AND seq = $2");
  // One writer of a clinic patient at a time, whichever robots' changes come at once.
  connection.prepare("clinic_patient_lock",
                     "SELECT pg_advisory_xact_lock(hashtext($1 || ':' || $2))");
  connection.prepare("clinic_patient",
                     "SELECT id, jsonb_build_object('pseudonym', pseudonym, 'affected_side', "
                     "affected_side, 'goals', goals, 'rom_limits_deg', rom_limits_deg, "
                     "'force_limit_n', force_limit_n)::text, clocks::text FROM clinic_patients "
                     "WHERE origin_instance = $1::uuid AND local_id = $2");
  connection.prepare("clinic_patient_survivor",
                     "SELECT s.origin_instance::text, s.local_id FROM clinic_patients p JOIN "
                     "clinic_patients s ON s.id = p.merged_into WHERE p.origin_instance = "
                     "$1::uuid AND p.local_id = $2");
  connection.prepare(
      "clinic_patient_upsert",
      "INSERT INTO clinic_patients(origin_instance, local_id, pseudonym, affected_side, goals, "
      "rom_limits_deg, force_limit_n, clocks) SELECT $1::uuid, $2, f->>'pseudonym', "
      "f->>'affected_side', f->'goals', f->'rom_limits_deg', (f->>'force_limit_n')::float8, "
      "$4::jsonb FROM (SELECT $3::jsonb AS f) AS x ON CONFLICT (origin_instance, local_id) DO "
      "UPDATE SET pseudonym = excluded.pseudonym, affected_side = excluded.affected_side, goals "
      "= excluded.goals, rom_limits_deg = excluded.rom_limits_deg, force_limit_n = "
      "excluded.force_limit_n, clocks = excluded.clocks, updated_at = now() RETURNING id");
  connection.prepare(
      "patient_change",
      "INSERT INTO clinic_patient_changes(device, seq, clinic_patient, hlc_physical_ms, "
      "hlc_counter, hlc_instance, changed_by, sample, outcome) SELECT $1, $2, $3, "
      "(s->'hlc'->>'physical_ms')::bigint, (s->'hlc'->>'counter')::bigint, "
      "(s->'hlc'->>'instance')::uuid, coalesce(s->>'changed_by', ''), s, $5::jsonb "
      "FROM (SELECT $4::jsonb AS s) AS x");
}

std::vector<ClinicPatientRecord> read_clinic_patients(pqxx::connection& connection,
                                                      const std::string& origin_instance,
                                                      std::int64_t local_id) {
  pqxx::read_transaction t(connection);
  // The patient, with the others of the same pseudonym (their flags change with it) and, when
  // its newest change renamed it, those of the pseudonym it had (their flag of it clears at
  // once, not at their next change), the one it was merged into and those merged into it; the
  // merged ones first, so that a robot re-points its record before it takes the merged one's.
  const pqxx::result rows = t.exec_params(R"sql(
WITH x AS (SELECT id, merged_into FROM clinic_patients
           WHERE origin_instance::text = $1 AND local_id = $2)
SELECT p.origin_instance::text, p.local_id, p.pseudonym, jsonb_build_object(
  'fields', jsonb_build_object('pseudonym', p.pseudonym, 'affected_side', p.affected_side,
    'goals', p.goals, 'rom_limits_deg', p.rom_limits_deg, 'force_limit_n', p.force_limit_n),
  'clocks', p.clocks, 'origin_device', clinic_origin_device(p.origin_instance),
  'possible_duplicates', coalesce((SELECT jsonb_agg(jsonb_build_object(
      'origin_instance', d.other_origin_instance, 'local_id', d.other_local_id,
      'robot', d.other_robot) ORDER BY d.other)
    FROM clinic_possible_duplicates d WHERE d.clinic_patient = p.id), '[]'),
  'merged_into', (SELECT jsonb_build_object('origin_instance', s.origin_instance,
      'local_id', s.local_id) FROM clinic_patients s WHERE s.id = p.merged_into),
  'merged_from', coalesce((SELECT jsonb_agg(jsonb_build_object(
      'origin_instance', m.origin_instance, 'local_id', m.local_id,
      'robot', clinic_origin_device(m.origin_instance)) ORDER BY m.id)
    FROM clinic_patients m WHERE m.merged_into = p.id), '[]'))::text
FROM clinic_patients p
WHERE $1 = '' OR p.id IN (SELECT id FROM x UNION SELECT merged_into FROM x
  UNION SELECT other FROM clinic_possible_duplicates WHERE clinic_patient IN (SELECT id FROM x)
  UNION SELECT id FROM clinic_patients WHERE merged_into IN (SELECT id FROM x)
  UNION SELECT id FROM clinic_patients WHERE pseudonym = (
    SELECT c.outcome->>'renamed_from' FROM clinic_patient_changes c
    WHERE c.clinic_patient IN (SELECT id FROM x) ORDER BY c.id DESC LIMIT 1))
ORDER BY p.merged_into IS NULL, p.id)sql",
                                          origin_instance, local_id);
  std::vector<ClinicPatientRecord> out;
  for (const auto& row : rows)
    out.push_back({row[0].c_str(), row[1].as<std::int64_t>(), row[2].c_str(), row[3].c_str()});
  return out;
}

std::optional<WriteResult> seen_before(pqxx::work& w, const char* topic, std::int64_t device,
                                       std::int64_t seq, const std::string& text) {
  const pqxx::result seen = w.exec_prepared("patient_change_seen", device, seq, text);
  if (seen.empty()) return std::nullopt;
  if (seen[0][0].as<bool>()) return WriteResult::duplicate;
  w.exec_prepared("conflict", topic, device, seen[0][1].c_str(), text);
  w.commit();
  std::cerr << "ankle-records: conflict on " << topic << " (device row " << device << ", seq "
            << seq << ")" << std::endl;
  return WriteResult::conflict;
}

WriteResult write_patient_change(pqxx::connection& connection, std::int64_t device,
                                 std::int64_t seq, const nlohmann::json& change) {
  const std::string text = change.dump();
  const nlohmann::json& id = change.at("clinic_id");
  std::string origin = id.at("origin_instance").get<std::string>();
  auto local_id = id.at("local_id").get<std::int64_t>();
  pqxx::work w(connection);
  if (const auto seen = seen_before(w, kPatientChangeTopic, device, seq, text)) return *seen;
  // A patient merged into another (the same person, docs/clinic.md): the change is that one's.
  const pqxx::result survivor = w.exec_prepared("clinic_patient_survivor", origin, local_id);
  nlohmann::json outcome_extra = nlohmann::json::object();
  if (!survivor.empty()) {
    origin = survivor[0][0].c_str();
    local_id = survivor[0][1].as<std::int64_t>();
    outcome_extra["merged_into"] = {{"origin_instance", origin}, {"local_id", local_id}};
  }
  w.exec_prepared("clinic_patient_lock", origin, std::to_string(local_id));
  std::optional<ClinicPatient> current;
  const pqxx::result stored = w.exec_prepared("clinic_patient", origin, local_id);
  if (!stored.empty())
    current = ClinicPatient{nlohmann::json::parse(stored[0][1].c_str()),
                            nlohmann::json::parse(stored[0][2].c_str())};
  MergeOutcome merged = merge_patient_change(current, change);
  merged.outcome.update(outcome_extra);
  // Renamed: the clinic patients of the pseudonym it had are published with it, since their
  // possible duplicates change too (read_clinic_patients).
  if (current && current->fields.value("pseudonym", std::string()) !=
                     merged.merged.fields.value("pseudonym", std::string()))
    merged.outcome["renamed_from"] = current->fields.value("pseudonym", std::string());
  const auto patient =
      w.exec_prepared("clinic_patient_upsert", origin, local_id, merged.merged.fields.dump(),
                      merged.merged.clocks.dump())[0][0]
          .as<std::int64_t>();
  w.exec_prepared("patient_change", device, seq, patient, text, merged.outcome.dump());
  w.commit();
  return WriteResult::inserted;
}

}  // namespace ankle::clinic
