// A patient's place in the clinic (docs/clinic.md, "The same pseudonym on two robots"): the
// robot that registered them, the patients of their pseudonym on other robots that may be the
// same person, and the therapist's confirmation that one is, which the records service merges.
#include <algorithm>

#include "ankle/json/api_input.hpp"
#include "ankle/json/record_json.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

json ref_json(const store::ClinicPatientRef& r) {
  return {{"clinic_id", {{"origin_instance", r.origin_instance}, {"local_id", r.local_id}}},
          {"robot", r.robot}};
}

json link_json(const store::ClinicLink& link) {
  json duplicates = json::array();
  for (const store::ClinicPatientRef& r : link.possible_duplicates)
    duplicates.push_back(ref_json(r));
  json clamped = json::array();
  for (const store::ClampedLimit& l : link.clamped)
    clamped.push_back({{"limit", l.limit}, {"clinic", l.clinic}, {"device", l.device}});
  return {{"from_robot", link.from_robot.empty() ? json() : json(link.from_robot)},
          {"clamped", std::move(clamped)},
          {"raise_held", link.raise_held},
          {"pseudonym_taken", link.pseudonym_taken.empty() ? json() : json(link.pseudonym_taken)},
          {"possible_duplicates", std::move(duplicates)},
          {"same_person_confirmed",
           link.same_person_confirmed ? ref_json(*link.same_person_confirmed) : json()}};
}

/// The clinic id `other` of a body: {"origin_instance": text, "local_id": integer}.
store::ClinicPatientRef other_of(const json& body) {
  const json other = body.value("other", json());
  if (!other.is_object() || !other.contains("origin_instance") ||
      !other["origin_instance"].is_string() || !other.contains("local_id") ||
      !other["local_id"].is_number_integer())
    fail(400, "invalid_type",
         "other must be the clinic id of the other patient: {\"origin_instance\", \"local_id\"}",
         "other");
  return {other["origin_instance"].get<std::string>(), other["local_id"].get<std::int64_t>(), ""};
}

/// The therapist confirms that the patient and one of their possible duplicates are one person:
/// the records service merges them (the more restrictive limits, the later of the other
/// fields) and every robot gets the one patient back.
HttpResponse confirm_same_person(Call& c) {
  const auto patient = c.api.store.patient(id_of(c.path[1], "patient"));
  if (!patient) fail(404, "not_found", "no such patient");
  c.need(Role::therapist);
  const store::ClinicPatientRef other = other_of(ankle::json::parse_body(c.request.body));
  const auto link = c.api.store.clinic_link(patient->id);
  if (!link) fail(404, "not_found", "no such patient");
  const auto flagged = std::find_if(
      link->possible_duplicates.begin(), link->possible_duplicates.end(),
      [&](const store::ClinicPatientRef& r) {
        return r.origin_instance == other.origin_instance && r.local_id == other.local_id;
      });
  if (flagged == link->possible_duplicates.end())
    fail(409, "not_a_possible_duplicate",
         "the clinic names no patient of this pseudonym with that clinic id", "other");
  c.audit.detail = json{{"same_person_confirmed", ref_json(*flagged)}}.dump();
  if (!c.api.store.confirm_same_person(patient->id, *flagged,
                                       c.user ? c.user->name : std::string()))
    fail(409, "not_a_possible_duplicate",
         "the clinic names no patient of this pseudonym with that clinic id", "other");
  return json_response(200, patient_with_clinic(c, *patient));
}

}  // namespace

json patient_with_clinic(Call& c, const store::Patient& p) {
  json out = ankle::json::patient(p);
  const auto link = c.api.store.clinic_link(p.id);
  out["clinic"] = link ? link_json(*link) : link_json({});
  return out;
}

void add_patient_clinic_routes(Router& router) {
  router.add("POST", {"patients", "*", "clinic-duplicate", "confirm"}, Lane::light,
             confirm_same_person);
}

}  // namespace ankle::daemon::routes
