// The store's records as the API's documents and back (record_json.hpp).
#include "ankle/json/record_json.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/json/active_json.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/control_json.hpp"
#include "ankle/json/core_json.hpp"

namespace ankle::json {

using nlohmann::json;

namespace {

json optional_number(const std::optional<double>& v) {
  return v ? json(*v) : json();
}
json optional_integer(const std::optional<int>& v) {
  return v ? json(*v) : json();
}
json optional_id(const std::optional<std::int64_t>& v) {
  return v ? json(*v) : json();
}
/// A number the writer may have written as null (not finite).
double number_or_nan(const json& v) {
  return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}
std::vector<double> numbers_or_nan(const json& v) {
  std::vector<double> out;
  out.reserve(v.size());
  for (const json& x : v)
    out.push_back(number_or_nan(x));
  return out;
}
std::optional<int> optional_int_of(const json& doc, const char* field) {
  if (!doc.contains(field) || doc[field].is_null()) return std::nullopt;
  return doc[field].get<int>();
}

/// The members a session has in the lists and in its own document.
json session_fields(const store::Session& s) {
  json j = {{"id", s.id},
            {"patient_id", s.patient_id},
            {"kind", std::string(store::to_string(s.kind))},
            {"side", std::string(core::to_string(s.side))},
            {"state", std::string(store::to_string(s.state))},
            {"progress", {{"cycle", s.cycle}, {"cycles", s.cycles()}, {"elapsed_s", s.elapsed_s}}},
            {"created_at", s.created_at},
            {"started_by", s.started_by},
            {"started_at", optional_number(s.started_at)},
            {"ended_at", optional_number(s.ended_at)},
            {"notes", s.notes.notes},
            {"pain_before", optional_integer(s.notes.pain_before)},
            {"pain_after", optional_integer(s.notes.pain_after)},
            {"end_reason", s.end_reason},
            {"stopped_by", s.stopped_by},
            {"continues_session_id", optional_id(s.continues_session_id)},
            {"continued_by_session_id", optional_id(s.continued_by_session_id)}};
  if (!s.robot.empty()) j["robot"] = s.robot;
  if (s.plan) j["plan"] = plan_spec(*s.plan);
  if (s.assessment) j["assessment"] = assessment_spec(*s.assessment);
  if (s.active) j["active"] = active_spec(*s.active);
  if (s.kind == store::SessionKind::assessment)
    j["assessment_result"] = s.assessment_result ? assessment_result(*s.assessment_result) : json();
  return j;
}

}  // namespace

json patient(const store::Patient& p) {
  json rom = json::object();
  for (const core::RomField& f : core::kRomFields)
    rom[std::string(core::to_string(f.limit))] = rounded_degrees(p.rom.*f.member);
  return {{"id", p.id},
          {"pseudonym", p.pseudonym},
          {"display_name", p.display_name},
          {"rom_limits_deg", std::move(rom)},
          {"force_limit_n", p.force_limit_n},
          {"affected_side", std::string(core::to_string(p.affected_side))}};
}

store::Patient patient_from_doc(const json& doc) {
  store::Patient p;
  p.pseudonym = doc.at("pseudonym").get<std::string>();
  p.display_name = doc.value("display_name", std::string());
  const json& rom = doc.at("rom_limits_deg");
  for (const core::RomField& f : core::kRomFields)
    p.rom.*f.member = core::deg_to_rad(rom.at(std::string(core::to_string(f.limit))).get<double>());
  p.force_limit_n = doc.at("force_limit_n").get<double>();
  // A limit history entry from before sides were kept has none: "unknown".
  const auto side = core::side_from_string(doc.value("affected_side", std::string("unknown")));
  if (!side) throw std::invalid_argument("affected_side is not left, right or unknown");
  p.affected_side = *side;
  return p;
}

json plan_record(const store::PlanRecord& p) {
  return {{"id", p.id},
          {"patient_id", p.patient_id},
          {"plan", plan_spec(p.plan)},
          {"created_at", p.created_at}};
}

void clinical_details_from_sample(const json& details, store::Session& s) {
  if (!details.is_object()) return;
  if (details.contains("side") && details["side"].is_string())
    s.side = core::side_from_string(details["side"].get<std::string>()).value_or(s.side);
  if (details.contains("notes") && details["notes"].is_string())
    s.notes.notes = details["notes"].get<std::string>();
  for (const auto& [field, target] : {std::pair{"pain_before", &s.notes.pain_before},
                                      std::pair{"pain_after", &s.notes.pain_after}})
    if (details.contains(field) && details[field].is_number_integer())
      *target = details[field].get<int>();
}

json session(const store::Session& s) {
  json j = session_fields(s);
  j["updated_at"] = s.updated_at;
  json reps = json::array();
  for (const store::Repetition& r : s.repetitions)
    reps.push_back(repetition(r));
  j["repetitions"] = std::move(reps);
  j["events"] = safety_events(s.events);
  if (s.active) {
    json results = json::array();
    for (std::size_t i = 0; i < s.active_results.size(); ++i) {
      json r = active_result(s.active_results[i]);
      r["curve"] =
          active_curve(i < s.active_curves.size() ? s.active_curves[i] : session::ActiveCurve{});
      results.push_back(std::move(r));
    }
    j["active_results"] = std::move(results);
    j["active_summary"] = active_summary(session::summarize_active(s.active_results));
  }
  return j;
}

json session_list_item(const store::Session& s) {
  return session_fields(s);
}

json sessions(const std::vector<store::Session>& list) {
  json out = json::array();
  for (const store::Session& s : list)
    out.push_back(session_list_item(s));
  return out;
}

json repetition(const store::Repetition& r) {
  return r.ended_unix_s ? repetition(r.report, *r.ended_unix_s) : repetition(r.report);
}

store::Repetition repetition_from_doc(const json& doc) {
  store::Repetition r;
  session::RepetitionReport& m = r.report;
  m.index = doc.at("index").get<int>();
  m.warmup = doc.at("warmup").get<bool>();
  m.paused = doc.at("paused").get<bool>();
  m.t_start_s = doc.at("t_start_s").get<double>();
  m.t_end_s = doc.at("t_end_s").get<double>();
  m.rom_positive_deg = number_or_nan(doc.at("rom_positive_deg"));
  m.rom_negative_deg = number_or_nan(doc.at("rom_negative_deg"));
  m.peak_force_n = number_or_nan(doc.at("peak_force_n"));
  m.constant_speed_fraction = number_or_nan(doc.at("constant_speed_fraction"));
  m.fluctuations = doc.at("fluctuations").get<int>();
  m.sparc = numbers_or_nan(doc.at("sparc"));
  m.ldlj = numbers_or_nan(doc.at("ldlj"));
  m.max_tracking_error_mm = number_or_nan(doc.at("max_tracking_error_mm"));
  if (doc.contains("ended_unix_s") && !doc["ended_unix_s"].is_null())
    r.ended_unix_s = doc["ended_unix_s"].get<double>();
  return r;
}

store::SafetyEventRecord safety_event_record(const safety::SafetyEvent& e,
                                             std::optional<std::int64_t> session_id) {
  double scale = 1.0;
  std::string unit(safety::unit_of(e.quantity));
  switch (e.quantity) {
    case safety::Quantity::length_m:
      scale = 1e3;
      unit = "mm";
      break;
    case safety::Quantity::angle_rad:
      scale = core::rad_to_deg(1.0);
      unit = "deg";
      break;
    case safety::Quantity::speed_rad_s:
      scale = core::rad_to_deg(1.0);
      unit = "deg/s";
      break;
    case safety::Quantity::accel_rad_s2:
      scale = core::rad_to_deg(1.0);
      unit = "deg/s^2";
      break;
    default:
      break;
  }
  store::SafetyEventRecord r;
  r.t_s = e.t_s;
  r.kind = std::string(safety::to_string(e.kind));
  r.value = e.value * scale;
  r.limit = e.limit * scale;
  r.unit = std::move(unit);
  r.action = std::string(safety::to_string(e.action));
  if (e.leg >= 0) r.leg = e.leg + 1;
  if (e.cob_id != 0) r.cob_id = static_cast<int>(e.cob_id);
  r.session_id = session_id;
  return r;
}

json safety_event(const store::SafetyEventRecord& e) {
  json j = {{"t_s", e.t_s},
            {"kind", e.kind},
            {"value", e.value},
            {"limit", e.limit},
            {"unit", e.unit},
            {"action", e.action},
            {"leg", optional_integer(e.leg)},
            {"session_id", e.session_id ? json(*e.session_id) : json()}};
  if (e.cob_id) j["cob_id"] = *e.cob_id;
  return j;
}

json safety_events(const std::vector<store::SafetyEventRecord>& list) {
  json out = json::array();
  for (const store::SafetyEventRecord& e : list)
    out.push_back(safety_event(e));
  return out;
}

store::SafetyEventRecord safety_event_from_doc(const json& doc) {
  store::SafetyEventRecord e;
  e.t_s = doc.at("t_s").get<double>();
  e.kind = doc.at("kind").get<std::string>();
  e.value = number_or_nan(doc.at("value"));
  e.limit = number_or_nan(doc.at("limit"));
  e.unit = doc.at("unit").get<std::string>();
  e.action = doc.at("action").get<std::string>();
  e.leg = optional_int_of(doc, "leg");
  e.cob_id = optional_int_of(doc, "cob_id");
  if (doc.contains("session_id") && !doc["session_id"].is_null())
    e.session_id = doc["session_id"].get<std::int64_t>();
  return e;
}

}  // namespace ankle::json
