// A patient's FHIR export from the records database (clinic_fhir.hpp): each robot's samples as
// the sessions the robot's export builds from, with the ankle, the notes and the pain its
// `session_notes` records brought (records schema 7).
#include "clinic_fhir.hpp"

#include <limits>
#include <nlohmann/json.hpp>
#include <pqxx/result>
#include <pqxx/transaction>
#include <vector>

#include "ankle/core/active_program.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/json/assessment_json.hpp"
#include "ankle/json/fhir.hpp"
#include "ankle/json/record_json.hpp"

namespace ankle::clinic {

namespace {

using nlohmann::json;

// The patient's sessions on every robot, oldest first, with what the builder reads of them. A
// robot is named by its device id; a re-imaged one's older rows (the same device id, another
// store instance, whose session ids start at 1 again) by the device id and that instance.
constexpr const char* kSessionsSql = R"sql(
WITH robot AS (
  SELECT d.id, d.software_version, CASE WHEN d.id = (SELECT n.id FROM devices n WHERE n.device_id =
      d.device_id ORDER BY n.last_seen DESC NULLS LAST, n.id DESC LIMIT 1) THEN d.device_id
    ELSE d.device_id || '@' || d.store_instance::text END AS name
  FROM devices d)
SELECT jsonb_build_object(
  'patient', (SELECT jsonb_build_object('id', p.id, 'affected_side', p.affected_side)
              FROM clinic_patients p WHERE p.pseudonym = $1 ORDER BY p.id LIMIT 1),
  'sessions', coalesce(jsonb_agg(jsonb_build_object(
      'robot', r.name, 'software_version', r.software_version, 'session_id', s.session_id,
      'state', s.state, 'state_unix_s', extract(epoch FROM s.state_at),
      'summary', ss.sample, 'assessment', a.sample, 'strength', sr.sample,
      'details', clinical_details(s.device, s.session_id),
      'repetitions', coalesce((SELECT jsonb_agg(jsonb_build_object('warmup', x.warmup,
          'rom_positive_deg', x.rom_positive_deg, 'rom_negative_deg', x.rom_negative_deg,
          'motion', x.motion) ORDER BY x.idx)
        FROM repetition_reports x WHERE x.device = s.device AND x.session_id = s.session_id),
        '[]'::jsonb))
    ORDER BY coalesce(ss.started_at, a.started_at, sr.started_at, s.state_at), r.name,
             s.session_id), '[]'::jsonb))::text
FROM sessions s JOIN robot r ON r.id = s.device
LEFT JOIN session_summaries ss ON ss.device = s.device AND ss.session_id = s.session_id
LEFT JOIN assessments a ON a.device = s.device AND a.session_id = s.session_id
LEFT JOIN strength_reports sr ON sr.device = s.device AND sr.session_id = s.session_id
WHERE s.patient_pseudonym = $1
)sql";

std::optional<double> unix_time(const json& sample, const char* field) {
  const double t = sample.is_object() ? sample.value(field, 0.0) : 0.0;
  return t > 0.0 ? std::optional<double>(t) : std::nullopt;
}

/// `name` of `motion`'s directions: +1 or −1.
int sign_of(core::Motion motion, const std::string& name) {
  return name == ankle::json::direction_name(motion, 1) ? 1 : -1;
}

/// One robot's session as the builder takes it: an assessment by its result, an active session
/// by its peaks, a therapy session by its repetitions.
store::Session session_of(const json& row, std::int64_t patient_id) {
  store::Session s;
  s.robot = row.at("robot").get<std::string>();
  s.id = row.at("session_id").get<std::int64_t>();
  s.patient_id = patient_id;
  ankle::json::clinical_details_from_sample(row.at("details"), s);
  const json& summary = row.at("summary");
  const json& assessment = row.at("assessment");
  const json& strength = row.at("strength");
  const json& ended = assessment.is_object() ? assessment
                      : strength.is_object() ? strength
                                             : summary;
  // The end's outcome, else the last state the robot said (a session still running, or whose
  // end never arrived).
  std::string state =
      ended.is_object() ? ended.value("outcome", std::string()) : row.value("state", std::string());
  if (state.empty() && row.at("state").is_string()) state = row.at("state").get<std::string>();
  s.state = store::session_state_from_string(state).value_or(store::SessionState::running);
  s.started_at = unix_time(ended, "started_unix_s");
  s.ended_at = unix_time(ended, "ended_unix_s");
  if (ended.is_object()) s.started_by = ended.value("started_by", std::string());
  s.created_at = s.started_at.value_or(row.value("state_unix_s", 0.0));
  if (assessment.is_object()) {
    s.kind = store::SessionKind::assessment;
    s.assessment_result = ankle::json::assessment_result_from_sample(assessment);
    if (s.state != store::SessionState::completed)
      s.end_reason =
          s.assessment_result->outcome == store::SessionState::aborted ? "aborted" : "stop";
    return s;
  }
  if (strength.is_object()) {
    const auto kind = core::active_kind_from_string(strength.at("mode").get<std::string>());
    const auto motion = core::motion_from_string(strength.at("motion").get<std::string>());
    if (kind && motion) {
      s.kind = store::session_kind_from_string(core::to_string(*kind)).value_or(s.kind);
      core::ActiveSpec spec;
      spec.kind = *kind;
      spec.motion = *motion;
      spec.side = core::side_from_string(strength.value("side", std::string()))
                      .value_or(core::Side::unknown);
      s.active = spec;
      if (s.side == core::Side::unknown) s.side = spec.side;
      for (const json& r : strength.at("results")) {
        core::ActiveResult result;
        result.kind = *kind;
        result.sign = sign_of(*motion, r.at("direction").get<std::string>());
        // NaN (not measured by the mode) arrives as null.
        result.peak_nm = r.at("peak_nm").is_number() ? r.at("peak_nm").get<double>()
                                                     : std::numeric_limits<double>::quiet_NaN();
        s.active_results.push_back(result);
      }
      s.end_reason = strength.value("end_reason", std::string());
      return s;
    }
  }
  std::string motion_name =
      summary.is_object() ? summary.value("motion", std::string()) : std::string();
  for (const json& r : row.at("repetitions")) {
    if (motion_name.empty()) motion_name = r.value("motion", std::string());
    store::Repetition rep;
    rep.report.warmup = r.value("warmup", false);
    const auto deg = [&](const char* f) {
      return r.at(f).is_number() ? r.at(f).get<double>() : std::numeric_limits<double>::quiet_NaN();
    };
    rep.report.rom_positive_deg = deg("rom_positive_deg");
    rep.report.rom_negative_deg = deg("rom_negative_deg");
    s.repetitions.push_back(rep);
  }
  if (const auto motion = core::motion_from_string(motion_name)) {
    core::PlanSpec plan;
    plan.motion = *motion;
    s.plan = plan;
  }
  return s;
}

}  // namespace

std::optional<std::string> clinic_fhir_bundle(pqxx::connection& connection,
                                              const std::string& pseudonym, double exported_at) {
  json found;
  {
    pqxx::read_transaction t(connection);
    found = json::parse(t.exec_params(kSessionsSql, pseudonym)[0][0].c_str());
  }
  const json& patient = found.at("patient");
  const json& rows = found.at("sessions");
  if (patient.is_null() && rows.empty()) return std::nullopt;
  ankle::json::FhirExport e;
  e.patient.pseudonym = pseudonym;
  if (patient.is_object()) {
    e.patient.id = patient.at("id").get<std::int64_t>();
    e.patient.affected_side = core::side_from_string(patient.value("affected_side", std::string()))
                                  .value_or(core::Side::unknown);
  }
  e.device_id = ankle::json::kFhirClinicExporter;
  e.exported_at = exported_at;
  for (const json& row : rows) {
    e.sessions.push_back(session_of(row, e.patient.id));
    const std::string& robot = e.sessions.back().robot;
    bool known = false;
    for (const ankle::json::FhirDevice& d : e.devices)
      known = known || d.device_id == robot;
    if (!known) e.devices.push_back({robot, row.value("software_version", std::string())});
  }
  return ankle::json::fhir_bundle(e).dump();
}

}  // namespace ankle::clinic
