// GET /patients/{id}/fhir: the patient's record as a FHIR R4 Bundle (ankle/json/fhir.hpp,
// docs/api.md "FHIR export") for the hospital's record, downloaded as a file. A therapist's
// export (it carries every session of the patient), audited like every request.
#include <chrono>

#include "ankle/json/fhir.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

constexpr const char* kVersion = ANKLE_VERSION;

HttpResponse export_fhir(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "patient");
  auto patient = c.api.store.patient(id);
  if (!patient) fail(404, "not_found", "no such patient");
  ankle::json::FhirExport e;
  e.patient = std::move(*patient);
  // Oldest first: the order a record is read in.
  const std::vector<store::Session> list = c.api.store.sessions(id);
  for (auto it = list.rbegin(); it != list.rend(); ++it)
    if (auto full = c.api.store.session(it->id)) e.sessions.push_back(std::move(*full));
  e.device_id = c.api.options.device_id;
  e.devices = {{e.device_id, kVersion}};
  e.exported_at =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  HttpResponse res{200, "application/fhir+json", ankle::json::fhir_bundle(e).dump(), {}};
  res.headers.emplace_back("Content-Disposition",
                           "attachment; filename=\"patient-" + std::to_string(id) + "-fhir.json\"");
  return res;
}

}  // namespace

void add_fhir_routes(Router& router) {
  router.add("GET", {"patients", "*", "fhir"}, Lane::heavy, export_fhir);
}

}  // namespace ankle::daemon::routes
