// /patients and /patients/{id}: pseudonymised patients and their limits, which may only
// narrow the device's (ankle/json/api_input.hpp normalise_patient).
#include "ankle/json/record_json.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

HttpResponse list(Call& c) {
  json out = json::array();
  for (const store::Patient& p : c.api.store.patients())
    out.push_back(ankle::json::patient(p));
  return json_response(200, out);
}

HttpResponse create(Call& c) {
  c.need(Role::therapist);
  return json_response(
      201, ankle::json::patient(c.api.store.add_patient(ankle::json::normalise_patient(
               ankle::json::parse_body(c.request.body), c.api.device.device_limits()))));
}

/// The patient the path names, or 404.
store::Patient existing(Call& c) {
  auto patient = c.api.store.patient(id_of(c.path[1], "patient"));
  if (!patient) fail(404, "not_found", "no such patient");
  return std::move(*patient);
}

HttpResponse get(Call& c) {
  return json_response(200, ankle::json::patient(existing(c)));
}

HttpResponse patch(Call& c) {
  const store::Patient before = existing(c);
  c.need(Role::therapist);
  return json_response(200, ankle::json::patient(change_patient(
                                c, before, ankle::json::parse_body(c.request.body))));
}

/// An unknown patient is 404 whatever the method.
HttpResponse other_method(Call& c) {
  (void)existing(c);
  c.wrong_method();
}

}  // namespace

store::Patient change_patient(Call& c, const store::Patient& before, const json& changes) {
  const std::int64_t id = before.id;
  // The loop took the patient's limits when the session started: a change now would not
  // reach the supervisor, so it waits until the session has ended.
  if (const auto active = c.api.device.active_session()) {
    const auto running = c.api.store.session(*active);
    if (running && running->patient_id == id)
      fail(409, "session_active",
           "the patient's session " + std::to_string(*active) +
               " is running: stop it before changing the limits");
  }
  const json before_doc = ankle::json::patient(before);
  json merged = before_doc;
  for (auto it = changes.begin(); it != changes.end(); ++it) {
    if (it.key() == "rom_limits_deg" && it->is_object()) {
      for (auto jt = it->begin(); jt != it->end(); ++jt)
        merged["rom_limits_deg"][jt.key()] = *jt;
    } else if (it.key() != "id") {
      merged[it.key()] = *it;
    }
  }
  const store::Patient normalised =
      ankle::json::normalise_patient(merged, c.api.device.device_limits());
  const json after_doc = ankle::json::patient(normalised);
  c.audit.detail = json{{"before",
                         {{"rom_limits_deg", before_doc["rom_limits_deg"]},
                          {"force_limit_n", before_doc["force_limit_n"]}}},
                        {"after",
                         {{"rom_limits_deg", after_doc["rom_limits_deg"]},
                          {"force_limit_n", after_doc["force_limit_n"]}}}}
                       .dump();
  auto updated = c.api.store.update_patient(id, normalised);
  if (!updated) fail(404, "not_found", "no such patient");
  return *updated;
}

std::int64_t existing_patient_id(Call& c) {
  return existing(c).id;
}

void add_patient_routes(Router& router) {
  router.add("GET", {"patients"}, Lane::light, list);
  router.add("POST", {"patients"}, Lane::light, create);
  router.add("GET", {"patients", "*"}, Lane::light, get);
  router.add("PATCH", {"patients", "*"}, Lane::light, patch);
  router.add(kAnyMethod, {"patients", "*"}, Lane::light, other_method);
}

}  // namespace ankle::daemon::routes
