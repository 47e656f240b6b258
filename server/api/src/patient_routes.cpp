// /patients and /patients/{id}: pseudonymised patients and their limits, which may only
// narrow the device's (ankle/json/api_input.hpp normalise_patient).
#include <sstream>

#include "ankle/json/record_json.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

HttpResponse list(Call& c) {
  json out = json::array();
  for (const store::Patient& p : c.api.store.patients())
    out.push_back(patient_with_clinic(c, p));
  return json_response(200, out);
}

HttpResponse create(Call& c) {
  c.need(Role::therapist);
  const store::LimitOrigin created{c.user ? c.user->name : std::string(), "created", {}, {}, {}};
  return json_response(201,
                       ankle::json::patient(c.api.store.add_patient(
                           ankle::json::normalise_patient(ankle::json::parse_body(c.request.body),
                                                          c.api.device.device_limits()),
                           created)));
}

/// The patient the path names, or 404.
store::Patient existing(Call& c) {
  auto patient = c.api.store.patient(id_of(c.path[1], "patient"));
  if (!patient) fail(404, "not_found", "no such patient");
  return std::move(*patient);
}

HttpResponse get(Call& c) {
  return json_response(200, patient_with_clinic(c, existing(c)));
}

/// `confirm_raise` of a body: the therapist confirmed raising limits (400 unless a boolean).
bool confirmed_raise(const json& body) {
  if (!body.contains("confirm_raise")) return false;
  if (!body["confirm_raise"].is_boolean())
    fail(400, "invalid_type", "confirm_raise must be true or false", "confirm_raise");
  return body["confirm_raise"].get<bool>();
}

HttpResponse patch(Call& c) {
  const store::Patient before = existing(c);
  c.need(Role::therapist);
  json body = ankle::json::parse_body(c.request.body);
  LimitRequest request;
  request.confirm_raise = confirmed_raise(body);
  body.erase("confirm_raise");
  return json_response(200, ankle::json::patient(change_patient(c, before, body, request)));
}

/// Limits as the API shows them: {"rom_limits_deg", "force_limit_n"}.
json limits_json(const core::RomLimits& rom, double force_limit_n) {
  store::Patient limits;
  limits.rom = rom;
  limits.force_limit_n = force_limit_n;
  json p = ankle::json::patient(limits);
  return {{"rom_limits_deg", std::move(p["rom_limits_deg"])},
          {"force_limit_n", std::move(p["force_limit_n"])}};
}

json limit_change_json(const store::LimitChange& ch) {
  const json p = limits_json(ch.rom, ch.force_limit_n);
  return {{"id", ch.id},
          {"patient_id", ch.patient_id},
          {"at", ch.at},
          {"username", ch.origin.username},
          {"source", ch.origin.source},
          {"session_id", ch.origin.session_id ? json(*ch.origin.session_id) : json()},
          {"restored_from", ch.origin.restored_from ? json(*ch.origin.restored_from) : json()},
          {"rom_limits_deg", p["rom_limits_deg"]},
          {"force_limit_n", p["force_limit_n"]},
          {"raised", ch.origin.raised}};
}

HttpResponse limit_history(Call& c) {
  json out = json::array();
  for (const store::LimitChange& ch : c.api.store.limit_changes(existing(c).id))
    out.push_back(limit_change_json(ch));
  return json_response(200, out);
}

/// Goes back to entry {change} of the patient's history: its limits become the patient's again
/// (a new entry, "restored"); a raise needs `confirm_raise` as any other.
HttpResponse restore_limits(Call& c) {
  const store::Patient before = existing(c);
  c.need(Role::therapist);
  const auto change = c.api.store.limit_change(id_of(c.path[3], "limit change"));
  if (!change || change->patient_id != before.id)
    fail(404, "not_found", "no such limit change of this patient");
  const json body =
      c.request.body.empty() ? json::object() : ankle::json::parse_body(c.request.body);
  const json p = limits_json(change->rom, change->force_limit_n);
  LimitRequest request{"restored", std::nullopt, change->id, confirmed_raise(body)};
  return json_response(
      200, ankle::json::patient(change_patient(
               c, before,
               {{"rom_limits_deg", p["rom_limits_deg"]}, {"force_limit_n", p["force_limit_n"]}},
               request)));
}

/// An unknown patient is 404 whatever the method.
HttpResponse other_method(Call& c) {
  (void)existing(c);
  c.wrong_method();
}

}  // namespace

namespace {

/// The loop took the patient's limits when the session started: a change now would not reach
/// the supervisor, so it waits until the session has ended.
void refuse_while_running(Call& c, std::int64_t patient_id) {
  if (const auto active = c.api.device.active_session()) {
    const auto running = c.api.store.session(*active);
    if (running && running->patient_id == patient_id)
      fail(409, "session_active",
           "the patient's session " + std::to_string(*active) +
               " is running: stop it before changing the limits");
  }
}

json clinic_raise_json(const store::ClinicRaise& r) {
  const json p = limits_json(r.rom, r.force_limit_n);
  return {{"raised", r.raised},
          {"rom_limits_deg", p["rom_limits_deg"]},
          {"force_limit_n", p["force_limit_n"]},
          {"received_at", r.received_at}};
}

/// The raise of the patient's limits that came from the clinic (another robot), held for a
/// therapist here (docs/clinic.md, "Patients across robots"); 404 when none is held.
HttpResponse clinic_raise(Call& c) {
  const auto raise = c.api.store.clinic_raise(existing(c).id);
  if (!raise) fail(404, "not_found", "no raise of this patient's limits from the clinic is held");
  return json_response(200, clinic_raise_json(*raise));
}

/// The therapist confirms it: the clinic's limits become the patient's (audited, a limit history
/// entry "clinic" by the therapist).
HttpResponse confirm_clinic_raise(Call& c) {
  const store::Patient before = existing(c);
  c.need(Role::therapist);
  refuse_while_running(c, before.id);
  const auto raise = c.api.store.clinic_raise(before.id);
  if (!raise) fail(404, "not_found", "no raise of this patient's limits from the clinic is held");
  c.audit.detail = json{{"clinic_raise_confirmed", clinic_raise_json(*raise)}}.dump();
  const auto updated =
      c.api.store.confirm_clinic_raise(before.id, c.user ? c.user->name : std::string());
  if (!updated) fail(404, "not_found", "no raise of this patient's limits from the clinic is held");
  return json_response(200, ankle::json::patient(*updated));
}

}  // namespace

store::Patient change_patient(Call& c, const store::Patient& before, const json& changes,
                              const LimitRequest& request) {
  const std::int64_t id = before.id;
  refuse_while_running(c, id);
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
  // Each limit raised above its value before (in the degrees and newtons the API shows).
  std::vector<std::string> raised;
  std::string raises;
  bool limits_changed = false;
  auto compare = [&](const std::string& name, const json& was, const json& now, const char* unit) {
    if (now != was) limits_changed = true;
    if (now.get<double>() <= was.get<double>()) return;
    raised.push_back(name);
    std::ostringstream m;
    m << (raises.empty() ? "" : ", ") << name << " " << was.get<double>() << unit << " → "
      << now.get<double>() << unit;
    raises += m.str();
  };
  for (const core::RomField& f : core::kRomFields) {
    const std::string name(core::to_string(f.limit));
    compare(name, before_doc["rom_limits_deg"][name], after_doc["rom_limits_deg"][name], "°");
  }
  compare("force_limit_n", before_doc["force_limit_n"], after_doc["force_limit_n"], " N");
  if (!raised.empty() && !request.confirm_raise)
    fail(409, "raise_unconfirmed",
         "raising " + raises + " needs the therapist's confirmation: send confirm_raise: true",
         "confirm_raise");
  json detail = {{"before",
                  {{"rom_limits_deg", before_doc["rom_limits_deg"]},
                   {"force_limit_n", before_doc["force_limit_n"]}}},
                 {"after",
                  {{"rom_limits_deg", after_doc["rom_limits_deg"]},
                   {"force_limit_n", after_doc["force_limit_n"]}}}};
  if (!raised.empty()) {
    detail["raise_confirmed"] = raised;  // the clinic's records look for this event
    detail["raises"] = raises;
  }
  c.audit.detail = detail.dump();
  std::optional<store::LimitOrigin> origin;
  if (limits_changed)
    origin = store::LimitOrigin{c.user ? c.user->name : std::string(), request.source,
                                request.session_id, request.restored_from, raised};
  auto updated = c.api.store.update_patient(id, normalised, origin);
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
  router.add("GET", {"patients", "*", "limit-history"}, Lane::light, limit_history);
  router.add("POST", {"patients", "*", "limit-history", "*", "restore"}, Lane::light,
             restore_limits);
  router.add("GET", {"patients", "*", "clinic-raise"}, Lane::light, clinic_raise);
  router.add("POST", {"patients", "*", "clinic-raise", "confirm"}, Lane::light,
             confirm_clinic_raise);
  add_patient_clinic_routes(router);
  router.add(kAnyMethod, {"patients", "*"}, Lane::light, other_method);
}

}  // namespace ankle::daemon::routes
