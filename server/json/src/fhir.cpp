// A patient's record as a FHIR R4 Bundle (fhir.hpp). The codes and their sources are listed in
// docs/api.md ("FHIR export"); the tests validate every Bundle against HL7's fhir.schema.json.
#include "ankle/json/fhir.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <optional>
#include <string_view>

#include "ankle/core/limits.hpp"

namespace ankle::json {

using nlohmann::json;

namespace {

constexpr const char* kSnomed = "http://snomed.info/sct";
constexpr const char* kUcum = "http://unitsofmeasure.org";
constexpr const char* kObservationCategory =
    "http://terminology.hl7.org/CodeSystem/observation-category";

/// FNV-1a over `text`, from `seed`: two of them make a stable uuid.
std::uint64_t fnv1a(std::string_view text, std::uint64_t seed) {
  std::uint64_t h = seed;
  for (const char ch : text) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001b3ULL;
  }
  return h;
}

/// "urn:uuid:…" for `key` on this device: the same record, the same uuid in every export
/// (RFC 4122's layout, version nibble 8, "custom": neither random nor a namespace hash).
std::string urn_uuid(const std::string& device_id, const std::string& key) {
  const std::string text = device_id + "/" + key;
  const std::uint64_t hi = fnv1a(text, 0xcbf29ce484222325ULL);
  const std::uint64_t lo = fnv1a(text, 0x84222325cbf29ce4ULL);
  std::array<char, 37> out{};
  (void)std::snprintf(
      out.data(), out.size(), "%08x-%04x-8%03x-%04x-%012llx", static_cast<unsigned>(hi >> 32U),
      static_cast<unsigned>((hi >> 16U) & 0xffffU), static_cast<unsigned>(hi & 0xfffU),
      static_cast<unsigned>(0x8000U | ((lo >> 48U) & 0x3fffU)),
      static_cast<unsigned long long>(lo & 0xffffffffffffULL));
  return "urn:uuid:" + std::string(out.data());
}

json coding(const char* system, const std::string& code, const std::string& display) {
  return {{"system", system}, {"code", code}, {"display", display}};
}

json reference(const std::string& urn) {
  return {{"reference", urn}};
}

/// A UCUM quantity: `ucum` "deg" or "N.m", rounded to 0.01 as recorded.
json quantity(double value, const char* ucum) {
  return {{"value", std::round(value * 100.0) / 100.0},
          {"unit", std::string_view(ucum) == "deg" ? "°" : "N·m"},
          {"system", kUcum},
          {"code", ucum}};
}

/// The ankle joint (SNOMED CT 70258002) of `side`: left and right as SNOMED CT expressions
/// refining it by laterality (272741003 = 7771000 left, 24028007 right).
json ankle_site(core::Side side) {
  std::string code = "70258002";
  std::string text = "Ankle joint";
  if (side == core::Side::left) {
    code += ":272741003=7771000";
    text = "Left ankle joint";
  } else if (side == core::Side::right) {
    code += ":272741003=24028007";
    text = "Right ankle joint";
  }
  return {{"coding", json::array({coding(kSnomed, code, text)})}, {"text", text}};
}

std::string capitalised(std::string_view s) {
  std::string out(s);
  if (!out.empty() && out[0] >= 'a' && out[0] <= 'z')
    out[0] = static_cast<char>(out[0] - 'a' + 'A');
  return out;
}

/// The direction of `motion` on the side of `sign`: "plantarflexion", "dorsiflexion", ...
std::string direction(core::Motion motion, int sign) {
  return std::string(core::to_string(core::rom_direction(core::axis_of(motion), sign)));
}

/// FHIR's Procedure.status of a stored session state.
const char* procedure_status(store::SessionState s) {
  switch (s) {
    case store::SessionState::created:
      return "preparation";
    case store::SessionState::completed:
      return "completed";
    case store::SessionState::stopped:
    case store::SessionState::aborted:
    case store::SessionState::interrupted:
      return "stopped";
    default:
      return "in-progress";
  }
}

bool ended(const store::Session& s) {
  return s.ended_at.has_value();
}

/// What one session's Observations share: who, where, when, from which procedure and device.
struct ObservationContext {
  const store::Session& session;
  std::string patient_urn, procedure_urn, device_urn;
};

/// One Observation: `measure` (the project's code, e.g. "plantarflexion-passive-rom") of the
/// session's ankle; a range of motion also carries SNOMED CT's "Range of joint movement".
json observation(const ObservationContext& c, const std::string& measure, const std::string& text,
                 bool range_of_motion, const json& value) {
  json codes = json::array();
  if (range_of_motion) codes.push_back(coding(kSnomed, "364564000", "Range of joint movement"));
  codes.push_back(coding(kFhirCodeSystem, measure, text));
  const double at =
      c.session.ended_at.value_or(c.session.started_at.value_or(c.session.created_at));
  json o = {
      {"resourceType", "Observation"},
      {"status", ended(c.session) ? "final" : "preliminary"},
      {"category",
       json::array({{{"coding", json::array({coding(kObservationCategory, "exam", "Exam")})}}})},
      {"code", {{"coding", codes}, {"text", text}}},
      {"subject", reference(c.patient_urn)},
      {"partOf", json::array({reference(c.procedure_urn)})},
      {"effectiveDateTime", fhir_instant(at)},
      {"bodySite", ankle_site(c.session.side)},
      {"device", reference(c.device_urn)},
      {"valueQuantity", value}};
  return o;
}

/// A therapy session's best angle reached per direction, over its comparable repetitions (the
/// warm-up ones ramp up and are left out unless there are no others).
std::vector<json> therapy_observations(const ObservationContext& c) {
  const store::Session& s = c.session;
  std::vector<const session::RepetitionReport*> reps;
  for (const store::Repetition& r : s.repetitions)
    if (!r.report.warmup) reps.push_back(&r.report);
  if (reps.empty())
    for (const store::Repetition& r : s.repetitions)
      reps.push_back(&r.report);
  std::vector<json> out;
  if (reps.empty() || !s.plan) return out;
  for (const int sign : {1, -1}) {
    std::optional<double> best;
    for (const session::RepetitionReport* r : reps) {
      const double v = sign > 0 ? r->rom_positive_deg : r->rom_negative_deg;
      if (std::isfinite(v)) best = std::max(best.value_or(v), v);
    }
    if (!best) continue;
    const std::string dir = direction(s.plan->motion, sign);
    out.push_back(observation(c, dir + "-reached-rom",
                              capitalised(dir) + ", largest angle reached in passive training",
                              true, quantity(*best, "deg")));
  }
  return out;
}

/// An assessment's passive range per direction, with the resistance where it ended.
std::vector<json> assessment_observations(const ObservationContext& c) {
  std::vector<json> out;
  if (!c.session.assessment_result) return out;
  const store::AssessmentResult& r = *c.session.assessment_result;
  for (const store::AssessmentDirection& d : r.directions) {
    const std::string dir = direction(r.motion, d.sign);
    json o = observation(c, dir + "-passive-rom",
                         capitalised(dir) + ", passive range found by a range assessment", true,
                         quantity(d.reached_deg, "deg"));
    o["component"] = json::array(
        {{{"code",
           {{"coding", json::array({coding(kFhirCodeSystem, "resistance-at-range-end",
                                           "Resistance where the assessment ended")})}}},
          {"valueQuantity", quantity(d.resistance_nm, "N.m")}}});
    out.push_back(std::move(o));
  }
  return out;
}

/// An active session's peak torque per direction over its contractions or strokes.
std::vector<json> active_observations(const ObservationContext& c) {
  std::vector<json> out;
  if (!c.session.active) return out;
  for (const int sign : {1, -1}) {
    std::optional<double> peak;
    for (const core::ActiveResult& r : c.session.active_results)
      if (r.sign == sign && std::isfinite(r.peak_nm))
        peak = std::max(peak.value_or(r.peak_nm), r.peak_nm);
    if (!peak) continue;
    const std::string dir = direction(c.session.active->motion, sign);
    const std::string mode(core::to_string(c.session.active->kind));
    std::string code = dir;
    code.append("-").append(mode).append("-peak-torque");
    std::string display = capitalised(dir);
    display.append(", peak ").append(mode).append(" torque");
    out.push_back(observation(c, code, display, false, quantity(*peak, "N.m")));
  }
  return out;
}

// A switch, so that a new session kind without its words fails to compile (-Wswitch) instead
// of failing the patient's whole export (isotonic, assist-as-needed and active range once did).
std::string_view procedure_text(store::SessionKind kind) {
  switch (kind) {
    case store::SessionKind::therapy:
      return "Passive range of motion training on the ankle robot";
    case store::SessionKind::assessment:
      return "Passive range of motion assessment on the ankle robot";
    case store::SessionKind::isometric:
      return "Isometric strength training on the ankle robot";
    case store::SessionKind::isokinetic:
      return "Isokinetic strength training on the ankle robot";
    case store::SessionKind::isotonic:
      return "Isotonic (active-resistive) training on the ankle robot";
    case store::SessionKind::assist_as_needed:
      return "Assist-as-needed training on the ankle robot";
    case store::SessionKind::active_rom:
      return "Active range of motion test on the ankle robot";
  }
  return "Training on the ankle robot";
}

json procedure(const ObservationContext& c, const std::string& device_id) {
  const store::Session& s = c.session;
  const std::string kind(store::to_string(s.kind));
  const std::string text(procedure_text(s.kind));
  json p = {{"resourceType", "Procedure"},
            {"identifier", json::array({{{"system", "urn:ankle-rehab:" + device_id + ":session"},
                                         {"value", std::to_string(s.id)}}})},
            {"status", procedure_status(s.state)},
            {"code",
             {{"coding", json::array({coding(kFhirCodeSystem, kind + "-session", text)})},
              {"text", text}}},
            {"subject", reference(c.patient_urn)},
            {"bodySite", json::array({ankle_site(s.side)})},
            {"usedReference", json::array({reference(c.device_urn)})}};
  if (s.started_at) {
    json period = {{"start", fhir_instant(*s.started_at)}};
    if (s.ended_at) period["end"] = fhir_instant(*s.ended_at);
    p["performedPeriod"] = period;
  }
  if (!s.started_by.empty())
    p["performer"] = json::array({{{"actor", {{"display", s.started_by}}}}});
  if (!s.end_reason.empty() && s.state != store::SessionState::completed)
    p["statusReason"] = {{"text", s.end_reason}};
  json notes = json::array();
  if (!s.notes.notes.empty()) notes.push_back({{"text", s.notes.notes}});
  if (s.notes.pain_before || s.notes.pain_after) {
    const auto rating = [](const std::optional<int>& v) {
      return v ? std::to_string(*v) : std::string("not asked");
    };
    notes.push_back({{"text", "Pain (0-10) before " + rating(s.notes.pain_before) + ", after " +
                                  rating(s.notes.pain_after)}});
  }
  if (!notes.empty()) p["note"] = notes;
  return p;
}

}  // namespace

std::string fhir_instant(double unix_s) {
  const auto whole = static_cast<std::time_t>(std::floor(unix_s));
  const int ms =
      std::clamp(static_cast<int>(std::lround((unix_s - std::floor(unix_s)) * 1000.0)), 0, 999);
  std::tm utc{};
  (void)gmtime_r(&whole, &utc);
  std::array<char, 32> text{};
  const std::size_t n = std::strftime(text.data(), text.size(), "%Y-%m-%dT%H:%M:%S", &utc);
  std::array<char, 8> millis{};
  (void)std::snprintf(millis.data(), millis.size(), ".%03dZ", ms);
  return std::string(text.data(), n) + millis.data();
}

json fhir_bundle(const FhirExport& e) {
  const std::string patient_key = "patient/" + std::to_string(e.patient.id);
  const std::string patient_urn = urn_uuid(e.device_id, patient_key);
  json entries = json::array();
  const auto add = [&](const std::string& urn, json resource) {
    entries.push_back({{"fullUrl", urn}, {"resource", std::move(resource)}});
  };
  // The pseudonym is the only identity the device keeps: no name, no display name.
  add(patient_urn,
      {{"resourceType", "Patient"},
       {"identifier", json::array({{{"system", "urn:ankle-rehab:" + e.device_id + ":pseudonym"},
                                    {"value", e.patient.pseudonym}}})},
       {"active", true}});
  // Each robot's records by its own identifiers: a session has the same uuid in the clinic's
  // export as in its robot's.
  for (const FhirDevice& d : e.devices)
    add(urn_uuid(d.device_id, "device"),
        {{"resourceType", "Device"},
         {"identifier",
          json::array({{{"system", "urn:ankle-rehab:device-id"}, {"value", d.device_id}}})},
         {"status", "active"},
         {"deviceName", json::array({{{"name", "3-UPRU/S parallel ankle rehabilitation robot"},
                                      {"type", "user-friendly-name"}}})},
         {"version", json::array({{{"value", "ankled " + d.software_version}}})}});
  for (const store::Session& s : e.sessions) {
    const std::string& robot = s.robot.empty() ? e.device_id : s.robot;
    const std::string key = "session/" + std::to_string(s.id);
    const ObservationContext c{s, patient_urn, urn_uuid(robot, key), urn_uuid(robot, "device")};
    add(c.procedure_urn, procedure(c, robot));
    std::vector<json> observations = s.kind == store::SessionKind::assessment
                                         ? assessment_observations(c)
                                     : store::is_active(s.kind) ? active_observations(c)
                                                                : therapy_observations(c);
    for (std::size_t i = 0; i < observations.size(); ++i)
      add(urn_uuid(robot, key + "/observation/" + std::to_string(i)), std::move(observations[i]));
  }
  return {{"resourceType", "Bundle"},
          {"identifier",
           {{"system", "urn:ankle-rehab:" + e.device_id + ":export"},
            {"value", patient_key + "@" + fhir_instant(e.exported_at)}}},
          {"type", "collection"},
          {"timestamp", fhir_instant(e.exported_at)},
          {"entry", std::move(entries)}};
}

}  // namespace ankle::json
