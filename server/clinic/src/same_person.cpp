// A therapist's confirmation that two clinic patients are one person (same_person.hpp).
#include "same_person.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <pqxx/result>
#include <pqxx/transaction>
#include <stdexcept>
#include <string>
#include <utility>

#include "ankle/clinic/patient_merge.hpp"
#include "clinic_patients.hpp"

namespace ankle::clinic {

using nlohmann::json;

namespace {

struct Row {
  std::int64_t id = 0;
  ClinicPatient patient;
  bool merged = false;
  json clinic_id;
};

std::optional<Row> row_of(pqxx::work& w, const json& clinic_id) {
  const pqxx::result r =
      w.exec_prepared("same_person_row", clinic_id.at("origin_instance").get<std::string>(),
                      clinic_id.at("local_id").get<std::int64_t>());
  if (r.empty()) return std::nullopt;
  return Row{r[0][0].as<std::int64_t>(),
             {json::parse(r[0][1].c_str()), json::parse(r[0][2].c_str())},
             !r[0][3].is_null(),
             clinic_id};
}

}  // namespace

void prepare_same_person(pqxx::connection& connection) {
  connection.prepare("same_person_row",
                     "SELECT id, jsonb_build_object('pseudonym', pseudonym, 'affected_side', "
                     "affected_side, 'goals', goals, 'rom_limits_deg', rom_limits_deg, "
                     "'force_limit_n', force_limit_n)::text, clocks::text, merged_into FROM "
                     "clinic_patients WHERE origin_instance = $1::uuid AND local_id = $2");
  connection.prepare(
      "same_person_keep",
      "UPDATE clinic_patients SET pseudonym = f->>'pseudonym', affected_side = "
      "f->>'affected_side', goals = f->'goals', rom_limits_deg = f->'rom_limits_deg', "
      "force_limit_n = (f->>'force_limit_n')::float8, clocks = $3::jsonb, updated_at = now() "
      "FROM (SELECT $2::jsonb AS f) AS x WHERE id = $1");
  connection.prepare("same_person_merged",
                     "UPDATE clinic_patients SET merged_into = $2, merged_at = now(), updated_at "
                     "= now() WHERE id = $1");
}

WriteResult write_same_person(pqxx::connection& connection, std::int64_t device, std::int64_t seq,
                              const json& confirmation) {
  const std::string text = confirmation.dump();
  const json& mine = confirmation.at("clinic_id");
  const json& other = confirmation.at("other");
  pqxx::work w(connection);
  if (const auto seen = seen_before(w, kSamePersonTopic, device, seq, text)) return *seen;
  // Both patients' writers wait, in one order whichever robot confirms (no deadlock).
  std::array<std::string, 2> keys;
  for (std::size_t i = 0; i < 2; ++i) {
    const json& id = i == 0 ? mine : other;
    keys.at(i) = id.at("origin_instance").get<std::string>() + ":" +
                 std::to_string(id.at("local_id").get<std::int64_t>());
  }
  std::sort(keys.begin(), keys.end());
  for (const std::string& key : keys) {
    const auto colon = key.rfind(':');
    w.exec_prepared("clinic_patient_lock", key.substr(0, colon), key.substr(colon + 1));
  }
  const std::optional<Row> a = row_of(w, mine);
  const std::optional<Row> b = row_of(w, other);
  if (!a && !b) throw std::invalid_argument("a confirmation of two patients the clinic has not");
  json outcome = {{"same_person", "refused"}};
  std::int64_t patient = a ? a->id : b->id;
  if (!a || !b) {
    outcome["why"] = "the clinic has not the other patient";
  } else if (a->merged || b->merged) {
    outcome["why"] = "one of them is merged into a patient already";
  } else if (a->patient.fields.at("pseudonym") != b->patient.fields.at("pseudonym")) {
    outcome["why"] = "their pseudonyms differ now";
  } else {
    // The one the clinic had first stays; the other names it from now on.
    const auto [kept, gone] = a->id < b->id ? std::pair(&*a, &*b) : std::pair(&*b, &*a);
    const MergeOutcome m = merge_same_person(kept->patient, gone->patient);
    w.exec_prepared("same_person_keep", kept->id, m.merged.fields.dump(), m.merged.clocks.dump());
    w.exec_prepared("same_person_merged", gone->id, kept->id);
    outcome = m.outcome;
    outcome["same_person"] = "merged";
    outcome["kept"] = kept->clinic_id;
    outcome["merged"] = gone->clinic_id;
    patient = kept->id;
  }
  w.exec_prepared("patient_change", device, seq, patient, text, outcome.dump());
  w.commit();
  return WriteResult::inserted;
}

}  // namespace ankle::clinic
