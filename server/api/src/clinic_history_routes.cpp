// GET /patients/{id}/clinic-sessions: the patient's sessions on the clinic's other robots
// (docs/clinic.md, "History from every robot"; docs/api.md), as the records service sent them
// with the clinic patient, for the History tab to show beside this robot's, labelled by robot
// and read-only. Their assessments are in GET /patients/{id}/assessments (assessment_routes.cpp).
#include <nlohmann/json.hpp>

#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

HttpResponse clinic_sessions(Call& c) {
  const std::int64_t patient = existing_patient_id(c);
  json out = json::array();
  for (const store::ClinicSession& s : c.api.store.clinic_sessions(patient)) {
    json summary = json::parse(s.summary_json, nullptr, false);
    if (!summary.is_object()) continue;  // written by this robot's import: never so
    summary.erase("device_id");
    summary.erase("patient_pseudonym");
    summary["robot"] = s.robot;
    out.push_back(std::move(summary));
  }
  return json_response(200, out);
}

}  // namespace

void add_clinic_history_routes(Router& router) {
  router.add("GET", {"patients", "*", "clinic-sessions"}, Lane::light, clinic_sessions);
}

}  // namespace ankle::daemon::routes
