// The same pseudonym registered on two robots while apart (docs/clinic.md, "The same pseudonym
// on two robots"): the records service flags the two clinic patients as possible duplicates
// (the import keeps the flag in the patient's clinic state, store_clinic_import.cpp); a
// therapist here confirms they are one person, and the confirmation leaves in the outbox, in
// its own transaction, for the records service to merge them.
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using detail::Statement;
using nlohmann::json;

namespace {

ClinicPatientRef ref_of(const json& j) {
  return {j.at("origin_instance").get<std::string>(), j.at("local_id").get<std::int64_t>(),
          j.value("robot", std::string())};
}

}  // namespace

std::optional<ClinicLink> Store::clinic_link(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT coalesce(clinic_state, '{}') FROM patients WHERE id = ?");
  if (!q.bind(1, patient_id).step()) return std::nullopt;
  ClinicLink link;
  {
    Statement held(db_, "SELECT 1 FROM clinic_pending_raises WHERE patient_id = ?");
    link.raise_held = held.bind(1, patient_id).step();
  }
  detail::read_stored("patient " + std::to_string(patient_id) + "'s clinic state", [&] {
    const json state = json::parse(q.text(0));
    if (!state.value("registered_here", false))
      link.from_robot = state.value("origin_device", std::string());
    for (const json& d : state.value("possible_duplicates", json::array()))
      link.possible_duplicates.push_back(ref_of(d));
    link.pseudonym_taken = state.value("pseudonym_taken", std::string());
    if (state.contains("same_person_confirmed"))
      link.same_person_confirmed = ref_of(state["same_person_confirmed"]);
    for (const json& c : state.value("clamped", json::array()))
      link.clamped.push_back({c.at("limit").get<std::string>(), c.at("clinic").get<double>(),
                              c.at("device").get<double>()});
  });
  return link;
}

bool Store::confirm_same_person(std::int64_t patient_id, const ClinicPatientRef& other,
                                const std::string& username) {
  const std::lock_guard lock(mutex_);
  exec("BEGIN IMMEDIATE");
  try {
    std::string state_text;
    {
      Statement q(db_, "SELECT coalesce(clinic_state, '{}') FROM patients WHERE id = ?");
      if (!q.bind(1, patient_id).step()) {
        exec("COMMIT");
        return false;
      }
      state_text = q.text(0);
    }
    json state;
    detail::read_stored("patient " + std::to_string(patient_id) + "'s clinic state",
                        [&] { state = json::parse(state_text); });
    json flagged;
    for (const json& d : state.value("possible_duplicates", json::array()))
      if (d.at("origin_instance") == other.origin_instance && d.at("local_id") == other.local_id)
        flagged = d;
    if (flagged.is_null()) {
      exec("COMMIT");
      return false;
    }
    detail::record_same_person(db_, patient_id, other, username);
    state["same_person_confirmed"] = flagged;
    Statement up(db_, "UPDATE patients SET clinic_state = ? WHERE id = ?");
    up.bind_all(state.dump(), patient_id).run();
    exec("COMMIT");
    return true;
  } catch (...) {
    rollback();
    throw;
  }
}

}  // namespace ankle::store
