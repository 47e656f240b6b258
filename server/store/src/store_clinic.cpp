// A patient's clinic record leaves the robot (docs/clinic.md, "Patients across robots"): each
// change of a patient's pseudonym, limits, side or goals goes into the outbox, in the change's
// own transaction, as a `clinic_patient_change` record for the clinic's records service. The
// record names the patient by clinic id (the store instance that registered them and their id
// there), never by name, and is stamped by the clinic's hybrid logical clock (core/hlc.hpp),
// whose state this store keeps (clinic_clock). It says which fields changed since the record
// sent before, and the stamp of the limits the change replaced, so that the records service
// tells a change made after seeing the clinic's limits from one made while apart. A
// therapist's confirmation that two clinic patients are one person leaves the same way.
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

#include "ankle/core/hlc.hpp"
#include "store_internal.hpp"

namespace ankle::store::detail {

using nlohmann::json;

namespace {

std::int64_t unix_now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

json goals_of(sqlite3* db, std::int64_t patient_id) {
  Statement q(db,
              "SELECT direction, side, target_deg, target_torque_nm, due_date, note FROM goals "
              "WHERE patient_id = ? ORDER BY id");
  q.bind(1, patient_id);
  json goals = json::array();
  while (q.step()) {
    json g = {{"direction", q.text(0)},
              {"side", q.text(1)},
              {"due_date", q.text(4)},
              {"note", q.text(5)}};
    g["target_deg"] = q.is_null(2) ? json(nullptr) : json(q.real(2));
    g["target_torque_nm"] = q.is_null(3) ? json(nullptr) : json(q.real(3));
    goals.push_back(std::move(g));
  }
  return goals;
}

/// The clinic's fields of a patient: what leaves the robot (never the name).
json clinic_fields(const std::string& pseudonym, const json& doc, json goals) {
  return {{"pseudonym", pseudonym},
          {"affected_side", doc.value("affected_side", std::string("unknown"))},
          {"rom_limits_deg", doc.at("rom_limits_deg")},
          {"force_limit_n", doc.at("force_limit_n")},
          {"goals", std::move(goals)}};
}

/// The fields of `now` that differ from `before` ("limits" for the ROM and force limits).
json changed_fields(const json& before, const json& now) {
  json changed = json::array();
  for (const char* field : {"pseudonym", "affected_side", "goals"})
    if (before.is_null() || before.value(field, json()) != now[field]) changed.push_back(field);
  if (before.is_null() || before.value("rom_limits_deg", json()) != now["rom_limits_deg"] ||
      before.value("force_limit_n", json()) != now["force_limit_n"])
    changed.push_back("limits");
  return changed;
}

json hlc_json(const core::Hlc& h) {
  return {{"physical_ms", h.physical_ms}, {"counter", h.counter}, {"instance", h.instance}};
}

/// The next stamp of this store's clock, kept in the same transaction.
core::Hlc next_stamp(sqlite3* db, const std::string& instance) {
  core::Hlc last;
  {
    Statement q(db, "SELECT physical_ms, counter FROM clinic_clock WHERE id = 1");
    if (!q.step()) throw StoreError("the database has no clinic clock");
    q.columns(last.physical_ms, last.counter);
  }
  core::Hlc stamp = core::hlc_tick(last, unix_now_ms(), instance);
  Statement up(db, "UPDATE clinic_clock SET physical_ms = ?, counter = ? WHERE id = 1");
  up.bind_all(stamp.physical_ms, stamp.counter).run();
  return stamp;
}

}  // namespace

void record_patient_change(sqlite3* db, std::int64_t patient_id, const std::string& changed_by) {
  std::string pseudonym, doc_text, instance;
  std::optional<std::string> origin, state_text;
  std::optional<std::int64_t> origin_local_id;
  {
    Statement q(db,
                "SELECT p.pseudonym, p.doc, p.clinic_origin, p.clinic_local_id, p.clinic_state, "
                "s.uuid FROM patients AS p, store_instance AS s WHERE p.id = ?");
    if (!q.bind(1, patient_id).step()) return;
    q.columns(pseudonym, doc_text, origin, origin_local_id, state_text, instance);
  }
  json fields;
  json state;
  read_stored("patient " + std::to_string(patient_id), [&] {
    fields = clinic_fields(pseudonym, json::parse(doc_text), goals_of(db, patient_id));
    state = state_text ? json::parse(*state_text) : json();
  });
  const json before = state.is_null() ? json() : state.at("fields");
  json changed = changed_fields(before, fields);
  if (changed.empty()) return;  // nothing the clinic keeps changed (the name, say)
  const core::Hlc stamp = next_stamp(db, instance);
  const json limits_base = state.is_null() ? json() : state.value("limits_hlc", json());
  const bool limits_changed = std::find(changed.begin(), changed.end(), "limits") != changed.end();

  json record = fields;
  record["clinic_id"] = {{"origin_instance", origin.value_or(instance)},
                         {"local_id", origin_local_id.value_or(patient_id)}};
  record["hlc"] = hlc_json(stamp);
  record["limits_base_hlc"] = limits_base;
  record["changed"] = changed;
  record["changed_by"] = changed_by;
  // Refused here, in the change's transaction, rather than sent never: a record the DDS side
  // may not send would hold back every later change of the patient, a lowered limit too.
  std::string text = record.dump();
  if (text.size() > kMaxOutboxSampleBytes)
    throw RecordTooLong("the patient's record for the clinic would be " +
                        std::to_string(text.size()) + " bytes, more than the " +
                        std::to_string(kMaxOutboxSampleBytes) +
                        " one DDS sample carries: remove goals or shorten their notes");
  (void)insert_outbox(db, kPatientChangeTopic, text);

  // The state kept beside (each field's stamp, where the patient came from) stays.
  json new_state = state.is_null() ? json::object() : state;
  new_state["fields"] = fields;
  new_state["limits_hlc"] = limits_changed ? hlc_json(stamp) : limits_base;
  for (const json& field : record["changed"])
    new_state["clocks"][field.get<std::string>()] = hlc_json(stamp);
  Statement up(db, "UPDATE patients SET clinic_state = ? WHERE id = ?");
  up.bind_all(new_state.dump(), patient_id).run();
}

void record_same_person(sqlite3* db, std::int64_t patient_id, const ClinicPatientRef& other,
                        const std::string& changed_by) {
  std::optional<std::string> origin;
  std::optional<std::int64_t> origin_local_id;
  std::string instance;
  {
    Statement q(db,
                "SELECT p.clinic_origin, p.clinic_local_id, s.uuid FROM patients AS p, "
                "store_instance AS s WHERE p.id = ?");
    if (!q.bind(1, patient_id).step()) throw StoreError("no patient " + std::to_string(patient_id));
    q.columns(origin, origin_local_id, instance);
  }
  const json record = {
      {"clinic_id",
       {{"origin_instance", origin.value_or(instance)},
        {"local_id", origin_local_id.value_or(patient_id)}}},
      {"other", {{"origin_instance", other.origin_instance}, {"local_id", other.local_id}}},
      {"hlc", hlc_json(next_stamp(db, instance))},
      {"changed_by", changed_by}};
  (void)insert_outbox(db, kSamePersonTopic, record.dump());
}

}  // namespace ankle::store::detail
