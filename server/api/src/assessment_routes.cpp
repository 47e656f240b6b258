// Range-of-motion assessments (docs/api.md, "Assessments"): an assessment is a session of its own
// kind, created and started through /sessions; here are how it is built and bounded, a patient's
// assessment results, and taking a result as the patient's new limits.
#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <sstream>
#include <vector>

#include "ankle/core/units.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/record_json.hpp"
#include "routes.hpp"

namespace ankle::daemon::routes {

core::Assessment build_assessment(const core::AssessmentSpec& spec, const ApiOptions& options,
                                  const safety::SafetyLimits& device) {
  try {
    return core::Assessment(spec, device.rom, core::deg_to_rad(options.plan_margin_deg));
  } catch (const core::PlanError& e) {
    // The message alone: the field travels in its own member.
    const std::string what = e.what();
    const std::string prefix = e.field() + ": ";
    fail(422, "invalid_assessment", what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what,
         e.field());
  }
}

core::ActiveProgram build_active(const core::ActiveSpec& spec, const ApiOptions& options,
                                 double loop_rate_hz, const safety::SafetyLimits& patient,
                                 const core::PassiveTorqueCurve& passive) {
  try {
    return core::ActiveProgram(spec, patient.rom, core::deg_to_rad(options.plan_margin_deg),
                               loop_rate_hz, passive);
  } catch (const core::PlanError& e) {
    const std::string what = e.what();
    const std::string prefix = e.field() + ": ";
    fail(422, "invalid_active", what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what,
         e.field());
  }
}

std::vector<store::Session> patient_assessments(store::Store& store, std::int64_t patient_id) {
  std::vector<store::Session> list = store.assessments(patient_id);
  std::vector<store::Session> others = store.clinic_assessments(patient_id);
  list.insert(list.end(), std::make_move_iterator(others.begin()),
              std::make_move_iterator(others.end()));
  // Newest first, whichever robot made it; one never started sorts last.
  std::stable_sort(list.begin(), list.end(), [](const store::Session& a, const store::Session& b) {
    return a.started_at.value_or(a.created_at) > b.started_at.value_or(b.created_at);
  });
  return list;
}

core::PassiveTorqueCurve last_passive_curve(store::Store& store, std::int64_t patient_id,
                                            core::Motion motion) {
  for (const store::Session& s : patient_assessments(store, patient_id)) {  // newest first
    if (!s.assessment_result || s.assessment_result->motion != motion) continue;
    std::array<std::vector<core::PassivePoint>, 2> curves;
    for (std::size_t d = 0; d < 2; ++d)
      for (const store::CurvePointDeg& p : s.assessment_result->curves[d]) {
        const double angle = core::deg_to_rad(p.angle_deg);
        if (curves[d].empty() || angle > curves[d].back().angle_rad)
          curves[d].push_back({angle, p.resistance_nm});
      }
    if (curves[0].empty() && curves[1].empty()) continue;
    return core::PassiveTorqueCurve(core::axis_of(motion), curves[0], curves[1]);
  }
  return {};
}

safety::SafetyLimits assessment_limits(const core::Assessment& a,
                                       const safety::SafetyLimits& patient,
                                       const safety::SafetyLimits& device, double margin_deg) {
  safety::SafetyLimits l = patient;
  // The assessment looks for the patient's own range on its axis, which may lie beyond the
  // limits stored so far: there the supervisor watches the device's ROM, or the range ends the
  // therapist set (with the planning margin the motion keeps inside them). The other axes do
  // not move and keep the patient's limits.
  const int axis = a.axis();
  const double margin = core::deg_to_rad(margin_deg);
  for (const int sign : {1, -1}) {
    const core::Limit limit = core::rom_direction(axis, sign);
    core::rom_bound(l.rom, limit) =
        std::min(core::rom_bound(device.rom, limit), a.range_end_rad(sign) + margin);
  }
  l.assessment_torque_nm = std::min(device.assessment_torque_nm, a.torque_bound_nm());
  return l;
}

namespace {

HttpResponse list(Call& c) {
  const std::int64_t patient = existing_patient_id(c);
  return json_response(200, ankle::json::sessions(patient_assessments(c.api.store, patient)));
}

/// The result of assessment session {id} as the patient's limits in its two directions: the
/// angle reached less a margin the therapist chooses.
HttpResponse apply_limits(Call& c) {
  c.need(Role::therapist);
  const std::int64_t id = id_of(c.path[1], "session");
  const auto s = c.api.store.session(id);
  if (!s) fail(404, "not_found", "no such session");
  if (s->kind != store::SessionKind::assessment)
    fail(409, "not_an_assessment", "session " + std::to_string(id) + " is not an assessment");
  if (!s->assessment_result || s->assessment_result->directions.empty())
    fail(409, "no_result", "the assessment found no range yet");
  const store::AssessmentResult& result = *s->assessment_result;
  const json body =
      c.request.body.empty() ? json::object() : ankle::json::parse_body(c.request.body);
  if (body.contains("margin_deg") && body["margin_deg"].is_number()) {
    const double m = body["margin_deg"].get<double>();
    if (!(m >= 0.0 && m <= 10.0))
      fail(422, "out_of_range", "the margin inside the range found must lie between 0° and 10°",
           "margin_deg");
  }
  const double margin_deg = ankle::json::number(body, "margin_deg", 0.0, 10.0, false, 2.0);
  const auto patient = c.api.store.patient(s->patient_id);
  if (!patient) fail(404, "not_found", "the session's patient is gone");
  json rom = json::object();
  for (const store::AssessmentDirection& d : result.directions) {
    const std::string direction = ankle::json::direction_name(result.motion, d.sign);
    const double limit = std::round((d.reached_deg - margin_deg) * 10.0) / 10.0;
    if (limit < 1.0) {
      std::ostringstream m;
      m.precision(1);
      m << std::fixed << "the " << direction << " found (" << d.reached_deg
        << "°) less a margin of " << margin_deg << "° leaves less than 1°: choose a smaller margin";
      fail(422, "out_of_range", m.str(), "margin_deg");
    }
    rom[direction] = limit;
  }
  if (body.contains("confirm_raise") && !body["confirm_raise"].is_boolean())
    fail(400, "invalid_type", "confirm_raise must be true or false", "confirm_raise");
  const LimitRequest request{"assessment", id, std::nullopt, body.value("confirm_raise", false)};
  const store::Patient updated = change_patient(c, *patient, {{"rom_limits_deg", rom}}, request);
  return json_response(
      200,
      {{"patient", ankle::json::patient(updated)},
       {"applied", {{"session_id", id}, {"margin_deg", margin_deg}, {"rom_limits_deg", rom}}}});
}

}  // namespace

void add_assessment_routes(Router& router) {
  router.add("GET", {"patients", "*", "assessments"}, Lane::light, list);
  router.add("POST", {"sessions", "*", "apply-limits"}, Lane::light, apply_limits);
}

}  // namespace ankle::daemon::routes
