// /sessions: a session is created with its plan checked against the patient's limits, then
// started, paused, resumed and stopped through the control loop; its clinical notes and its
// telemetry as CSV.
#include <algorithm>
#include <mutex>

#include "ankle/json/active_json.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/json/protocol_json.hpp"
#include "ankle/json/record_json.hpp"
#include "ankle/recording/telemetry_csv.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

HttpResponse list(Call& c) {
  std::optional<std::int64_t> patient;
  if (c.request.query.count("patient_id") != 0)
    patient = id_of(c.request.query.at("patient_id"), "patient");
  return json_response(200, ankle::json::sessions(c.api.store.sessions(patient)));
}

/// The notes a session may be created with, checked before anything is stored.
void store_notes(Call& c, const store::SessionNotes& notes, std::int64_t id) {
  if (!notes.notes.empty() || notes.pain_before || notes.pain_after)
    c.api.store.set_session_notes(id, notes);
}

/// The session as the API shows it, with the library plan it came from and its step.
json session_doc(Call& c, const store::Session& s) {
  json j = ankle::json::session(s);
  const store::SessionProtocol p = c.api.store.session_protocol(s.id);
  j["library_plan_id"] = p.library_plan_id ? json(*p.library_plan_id) : json();
  j["protocol"] = p.step ? ankle::json::protocol_step(*p.step) : json();
  return j;
}

HttpResponse session_response(Call& c, unsigned status, std::int64_t id) {
  return json_response(status, session_doc(c, *c.api.store.session(id)));
}

/// The ankle a new session trains: the body's `side`, else the patient's affected one.
core::Side session_side(const json& body, const store::Patient& patient) {
  return ankle::json::side_field(body, "side", patient.affected_side);
}

HttpResponse create_assessment(Call& c, const json& body, const store::Patient& patient) {
  const core::AssessmentSpec spec = ankle::json::assessment_from_json(body["assessment"]);
  (void)build_assessment(spec, c.api.options, c.api.device.device_limits());
  const core::Side side = session_side(body, patient);
  store::SessionNotes notes;
  ankle::json::merge_session_notes(body, notes);
  const std::int64_t id = c.api.store.add_session(patient.id, spec, side);
  store_notes(c, notes, id);
  return session_response(c, 201, id);
}

HttpResponse create_active(Call& c, const json& body, const store::Patient& patient) {
  core::ActiveSpec spec = ankle::json::active_from_json(body["active"]);
  // The program's own `side` (older clients) and the session's must name the same ankle.
  const bool program_named = body["active"].contains("side") && !body["active"]["side"].is_null();
  if (program_named && body.contains("side") && !body["side"].is_null() &&
      session_side(body, patient) != spec.side)
    fail(422, "out_of_range", "side and active.side name different ankles", "side");
  if (!program_named) spec.side = session_side(body, patient);
  // Held still, a leg's frozen load cell is seen only by its drive's own effort (docs/safety.md).
  const std::string& no_effort = c.api.device.legs_without_effort();
  if (!no_effort.empty())
    fail(409, "wrong_state",
         "active programs need every drive's own effort (torque actual 0x6077) to see a load "
         "cell frozen while the foot is held; the bus description has none for " +
             no_effort,
         "active");
  (void)build_active(spec, c.api.options, c.api.device.loop_rate_hz(),
                     ankle::json::patient_limits(patient, c.api.device.device_limits()));
  store::SessionNotes notes;
  ankle::json::merge_session_notes(body, notes);
  const std::int64_t id = c.api.store.add_session(patient.id, spec);
  store_notes(c, notes, id);
  return session_response(c, 201, id);
}

/// A therapy session of `spec` (of a library plan when `protocol` names one), checked against
/// the patient's limits.
HttpResponse create_therapy(Call& c, const json& body, const store::Patient& patient,
                            const core::PlanSpec& spec, const store::SessionProtocol& protocol) {
  const core::Plan plan = build_plan(spec, c.api.options.max_session_s);
  const safety::SafetyLimits limits =
      ankle::json::patient_limits(patient, c.api.device.device_limits());
  const auto violations =
      plan_violations(plan, c.api.device.kinematics(), limits, c.api.options.plan_margin_deg);
  if (!violations.empty()) return out_of_limits(violations);
  const core::Side side = session_side(body, patient);
  store::SessionNotes notes;
  ankle::json::merge_session_notes(body, notes);  // checked before anything is stored
  const std::int64_t id = protocol.library_plan_id
                              ? c.api.store.add_library_session(patient.id, spec, side, protocol)
                              : c.api.store.add_session(patient.id, spec, side);
  store_notes(c, notes, id);
  return session_response(c, 201, id);
}

/// POST /sessions {"library_plan_id"}: the library plan as its progression stands for the
/// patient today (held at their limits, said in the step's words).
HttpResponse create_from_library(Call& c, const json& body, const store::Patient& patient) {
  const auto lib = c.api.store.library_plan(
      ankle::json::required(body, "library_plan_id", &json::is_number_integer, "an integer")
          .get<std::int64_t>());
  if (!lib) fail(404, "not_found", "no such plan in the library", "library_plan_id");
  if (lib->retired_at)
    fail(409, "plan_retired", "the library plan is retired: bring it back in use or choose another",
         "library_plan_id");
  const TodayPlan today = library_today(c, *lib, patient);
  return create_therapy(c, body, patient, today.plan, {lib->id, today.step});
}

HttpResponse create(Call& c) {
  c.need(Role::therapist);
  const json body = ankle::json::parse_body(c.request.body);
  const std::int64_t patient_id =
      ankle::json::required(body, "patient_id", &json::is_number_integer, "an integer");
  const auto patient = c.api.store.patient(patient_id);
  if (!patient) fail(404, "not_found", "no such patient");
  if (body.contains("assessment") && !body.contains("plan"))
    return create_assessment(c, body, *patient);
  if (body.contains("active") && !body.contains("plan")) return create_active(c, body, *patient);
  if (body.contains("library_plan_id") && !body.contains("plan"))
    return create_from_library(c, body, *patient);
  if (!body.contains("plan"))
    fail(422, "missing_field", "plan, library_plan_id, assessment or active is required", "plan");
  return create_therapy(c, body, *patient, ankle::json::plan_from_json(body["plan"]), {});
}

/// POST /sessions with an Idempotency-Key: the first answer (status and body) is kept per user
/// for a day and given again to a repeat with the same body (a double tap, a client's retry);
/// the same key with another body is 422 `idempotency_key_reused`. Keyed creations run one at a
/// time, so that a double tap's two requests cannot both create. A 5xx is not kept: the repeat
/// tries again.
HttpResponse create_idempotent(Call& c) {
  const std::string& key = c.request.idempotency_key;
  if (key.empty()) return create(c);
  c.need(Role::therapist);
  if (key.size() > 255 || std::any_of(key.begin(), key.end(), [](char ch) {
        return static_cast<unsigned char>(ch) < 0x21 || static_cast<unsigned char>(ch) > 0x7e;
      }))
    fail(400, "bad_request", "Idempotency-Key must be 1 to 255 visible ASCII characters",
         "Idempotency-Key");
  const std::string request = ankle::json::parse_body(c.request.body).dump();
  static std::mutex creating;
  const std::lock_guard lock(creating);
  const std::int64_t user = c.user->id;
  if (const auto kept = c.api.store.idempotent_response(user, key)) {
    if (kept->request != request)
      fail(422, "idempotency_key_reused",
           "this Idempotency-Key came with another request: use a new key for a new session",
           "Idempotency-Key");
    return {kept->status, "application/json", kept->body, {{"Idempotent-Replayed", "true"}}};
  }
  HttpResponse r;
  try {
    r = create(c);
  } catch (const ankle::json::ApiError& e) {
    if (e.status >= 500) throw;
    r = error_response(e);  // a refusal is an answer too: its repeat gets it again
  }
  c.api.store.keep_idempotent_response(user, key, {request, r.status, r.body});
  return r;
}

/// The session the path names, or 404.
store::Session existing(Call& c, std::int64_t id) {
  auto s = c.api.store.session(id);
  if (!s) fail(404, "not_found", "no such session");
  return *s;
}

// The clinical record of a session, in any state (pain after comes after the end), and its
// side (a record migrated as "unknown" gets its side later).
HttpResponse patch_notes(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "session");
  const store::Session before = existing(c, id);
  store::SessionNotes notes = before.notes;
  const json body = ankle::json::parse_body(c.request.body);
  const core::Side side = ankle::json::side_field(body, "side", before.side);
  ankle::json::merge_session_notes(body, notes);
  c.api.store.set_session_notes(id, notes);
  if (side != before.side) c.api.store.set_session_side(id, side);
  return session_response(c, 200, id);
}

HttpResponse get(Call& c) {
  return json_response(200, session_doc(c, existing(c, id_of(c.path[1], "session"))));
}

HttpResponse telemetry_csv(Call& c) {
  const std::int64_t id = id_of(c.path[1], "session");
  (void)existing(c, id);
  HttpResponse res{200,
                   "text/csv; charset=utf-8",
                   session::telemetry_csv(c.api.store.telemetry(id), store::kTelemetryRecordHz),
                   {}};
  res.headers.emplace_back("Content-Disposition",
                           "attachment; filename=\"session-" + std::to_string(id) + ".csv\"");
  return res;
}

/// The session with the state the loop acknowledged, which the store may not have yet.
HttpResponse acknowledged(Call& c, std::int64_t id, control::SessionState state) {
  store::Session s = *c.api.store.session(id);
  s.state = store::session_state(state);
  return json_response(200, ankle::json::session(s));
}

/// POST /sessions/{id}/start: the session's plan or assessment checked against the patient's
/// limits as they are now, then started on the device.
HttpResponse start(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "session");
  const store::Session s = existing(c, id);
  if (s.state != store::SessionState::created)
    fail(409, "wrong_state",
         "the session is " + std::string(store::to_string(s.state)) + ": create a new one");
  const auto patient = c.api.store.patient(s.patient_id);
  if (!patient) fail(404, "not_found", "the session's patient is gone");
  const safety::SafetyLimits& device = c.api.device.device_limits();
  // The patient's limits may have been lowered since the session was created.
  safety::SafetyLimits limits = ankle::json::patient_limits(*patient, device);
  DeviceService::SessionProgram program;
  if (s.kind == store::SessionKind::assessment) {
    program.assessment = std::make_shared<const core::Assessment>(
        build_assessment(*s.assessment, c.api.options, device));
    limits = assessment_limits(*program.assessment, limits, device, c.api.options.plan_margin_deg);
  } else if (store::is_active(s.kind)) {
    // Checked against the patient's limits as they are now.
    program.active = std::make_shared<const core::ActiveProgram>(
        build_active(*s.active, c.api.options, c.api.device.loop_rate_hz(), limits,
                     last_passive_curve(c.api.store, s.patient_id, s.active->motion)));
  } else {
    program.plan =
        std::make_shared<const core::Plan>(build_plan(*s.plan, c.api.options.max_session_s));
    const auto violations = plan_violations(*program.plan, c.api.device.kinematics(), limits,
                                            c.api.options.plan_margin_deg);
    if (!violations.empty()) return out_of_limits(violations);
  }
  const CommandResult res = c.api.device.start_session(
      id, program, limits, {patient->id, patient->pseudonym, c.user->name});
  require_accepted(c.api.device, res);
  return acknowledged(c, id, res.state);
}

/// POST /sessions/{id}/continue: a new session of the repetitions a stopped, aborted (e-stop)
/// or interrupted therapy session did not do (its warm-up's rest too), on the same ankle,
/// linked to it, checked against the patient's limits as they are now. A session is continued
/// once: a second tap is 409 `already_continued`, which names the continuation.
HttpResponse continue_session(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "session");
  static std::mutex continuing;  // a double tap's two requests cannot both create one
  const std::lock_guard lock(continuing);
  const store::Session s = existing(c, id);
  if (s.kind != store::SessionKind::therapy || !s.plan)
    fail(409, "nothing_to_continue", "only a plan's repetitions can be continued");
  if (s.state != store::SessionState::stopped && s.state != store::SessionState::aborted &&
      s.state != store::SessionState::interrupted)
    fail(409, "nothing_to_continue",
         "the session is " + std::string(store::to_string(s.state)) +
             ": only a stopped, aborted or interrupted one has repetitions left");
  if (s.continued_by_session_id)
    fail(409, "already_continued",
         "session " + std::to_string(*s.continued_by_session_id) + " continues this one");
  const int remaining = s.plan->cycles - s.cycle;
  if (remaining <= 0) fail(409, "nothing_to_continue", "every repetition of the session was done");
  const auto patient = c.api.store.patient(s.patient_id);
  if (!patient) fail(404, "not_found", "the session's patient is gone");
  core::PlanSpec spec = *s.plan;
  spec.cycles = remaining;
  spec.warmup_cycles = std::max(0, spec.warmup_cycles - s.cycle);
  const core::Plan plan = build_plan(spec, c.api.options.max_session_s);
  const auto violations =
      plan_violations(plan, c.api.device.kinematics(),
                      ankle::json::patient_limits(*patient, c.api.device.device_limits()),
                      c.api.options.plan_margin_deg);
  if (!violations.empty()) return out_of_limits(violations);
  c.audit.detail = "continues session " + std::to_string(id) + ": " + std::to_string(remaining) +
                   " of " + std::to_string(s.plan->cycles) + " repetitions";
  // A library plan's session continues as the same step of it.
  const store::SessionProtocol protocol = c.api.store.session_protocol(id);
  return session_response(
      c, 201,
      protocol.library_plan_id
          ? c.api.store.add_library_session(s.patient_id, spec, s.side, protocol, id)
          : c.api.store.add_session(s.patient_id, spec, s.side, id));
}

/// POST /sessions/{id}/pause, /resume and /stop: `Kind` for the device's active session.
template <control::CommandKind Kind>
HttpResponse command(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "session");
  (void)existing(c, id);
  const CommandResult res = c.api.device.session_command(id, Kind);
  if (!res.accepted && !res.timed_out && !res.device_refused && c.api.device.active_session() != id)
    fail(409, "wrong_state",
         "the session is " + std::string(store::to_string(existing(c, id).state)) + ", not active");
  require_accepted(c.api.device, res);
  if constexpr (Kind == control::CommandKind::stop)
    c.api.store.set_session_stopped_by(id, c.user->name);
  return acknowledged(c, id, res.state);
}

}  // namespace

void add_session_routes(Router& router) {
  router.add("GET", {"sessions"}, Lane::light, list);
  router.add("POST", {"sessions"}, Lane::heavy, create_idempotent);
  router.add("PATCH", {"sessions", "*"}, Lane::light, patch_notes);
  router.add("GET", {"sessions", "*"}, Lane::light, get);
  router.add("GET", {"sessions", "*", "telemetry.csv"}, Lane::heavy, telemetry_csv);
  router.add("POST", {"sessions", "*", "start"}, Lane::light, start);
  router.add("POST", {"sessions", "*", "continue"}, Lane::heavy, continue_session);
  router.add("POST", {"sessions", "*", "pause"}, Lane::light, command<control::CommandKind::pause>);
  router.add("POST", {"sessions", "*", "resume"}, Lane::light,
             command<control::CommandKind::resume>);
  router.add("POST", {"sessions", "*", "stop"}, Lane::light, command<control::CommandKind::stop>);
}

}  // namespace ankle::daemon::routes
