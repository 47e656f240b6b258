#include "ankle/json/control_json.hpp"

#include <algorithm>
#include <cmath>

#include "ankle/core/units.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/json/record_json.hpp"

namespace ankle::json {

nlohmann::json safety_event(const safety::SafetyEvent& e) {
  nlohmann::json j = safety_event(safety_event_record(e, std::nullopt));
  j.erase("session_id");  // no session to name
  return j;
}

nlohmann::json repetition(const session::RepetitionReport& r) {
  return {{"index", r.index},
          {"warmup", r.warmup},
          {"paused", r.paused},
          {"t_start_s", r.t_start_s},
          {"t_end_s", r.t_end_s},
          {"rom_positive_deg", r.rom_positive_deg},
          {"rom_negative_deg", r.rom_negative_deg},
          {"peak_force_n", r.peak_force_n},
          {"constant_speed_fraction", r.constant_speed_fraction},
          {"fluctuations", r.fluctuations},
          {"sparc", r.sparc},
          {"ldlj", r.ldlj},
          {"max_tracking_error_mm", r.max_tracking_error_mm}};
}

nlohmann::json repetition(const session::RepetitionReport& r, double ended_unix_s) {
  nlohmann::json j = repetition(r);
  j["ended_unix_s"] = ended_unix_s;
  return j;
}

nlohmann::json degrees(const std::array<double, 3>& rad) {
  return {core::rad_to_deg(rad[0]), core::rad_to_deg(rad[1]), core::rad_to_deg(rad[2])};
}
nlohmann::json millimetres(const std::array<double, 3>& m) {
  return {m[0] * 1e3, m[1] * 1e3, m[2] * 1e3};
}

nlohmann::json hazard_names(std::uint32_t mask) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t h = 0; h < safety::kHazardCount; ++h)
    if ((mask >> h) & 1U)
      out.push_back(std::string(safety::to_string(static_cast<safety::Hazard>(h))));
  return out;
}

nlohmann::json telemetry(const control::TelemetrySample& s, double sample_unix_s) {
  return {{"t_s", s.t_s},
          {"sample_unix_s", sample_unix_s},
          {"state", std::string(control::to_string(s.state))},
          {"session_id", s.session_id},
          {"plan_t_s", s.plan_t_s},
          {"repetition", s.repetition},
          {"planned_pose_deg", degrees(s.planned_pose_rad)},
          {"measured_pose_deg", degrees(s.measured_pose_rad)},
          {"planned_rate_deg_s", degrees(s.planned_rate_rad_s)},
          {"measured_rate_deg_s", degrees(s.measured_rate_rad_s)},
          {"commanded_mm", millimetres(s.commanded_displacement_m)},
          {"displacement_mm", millimetres(s.actual_displacement_m)},
          {"force_n", s.force_n},
          {"torque_nm", s.torque_nm},
          {"assessment",
           s.assessment_sign == 0
               ? nlohmann::json()
               : nlohmann::json{{"sign", s.assessment_sign}, {"resistance_nm", s.resistance_nm}}},
          {"active", !s.active ? nlohmann::json()
                               : nlohmann::json{{"phase", core::to_string(s.active_phase)},
                                                {"push_sign", s.push_sign},
                                                {"index", s.active_index},
                                                {"patient_torque_nm", s.patient_torque_nm},
                                                {"target", core::rad_to_deg(s.active_target)}}},
          {"strap_closed", s.strap_closed},
          {"io_known", s.io_known},
          {"buckle_powered", s.buckle_powered},
          {"latched", s.latched},
          {"faults", hazard_names(s.latched_hazards)}};
}

nlohmann::json session_state_event(std::int64_t session_id, const std::string& patient_pseudonym,
                                   control::SessionState state, int cycle, int cycles,
                                   double elapsed_s) {
  return {{"id", session_id},
          {"patient_pseudonym", patient_pseudonym},
          {"event", "state"},
          {"state", std::string(control::to_string(state))},
          {"progress", {{"cycle", cycle}, {"cycles", cycles}, {"elapsed_s", elapsed_s}}}};
}

nlohmann::json repetition_event(const SessionContext& session, const core::PlanSpec& plan,
                                const nlohmann::json& repetition) {
  return {{"id", session.id},
          {"patient_pseudonym", session.patient_pseudonym},
          {"started_by", session.started_by},
          {"started_unix_s", session.started_unix_s},
          {"event", "repetition"},
          {"plan", plan_spec(plan)},
          {"repetition", repetition}};
}

nlohmann::json summary_event(const SessionContext& session, const nlohmann::json& summary) {
  return {{"id", session.id},
          {"patient_pseudonym", session.patient_pseudonym},
          {"event", "summary"},
          {"summary", summary}};
}

nlohmann::json session_summary(std::string_view outcome, const core::Plan& planned,
                               const std::vector<session::RepetitionReport>& repetitions,
                               double duration_s, int safety_events, const SessionContext& session,
                               double ended_unix_s) {
  const core::PlanSpec& plan = planned.spec();
  double rom_pos = 0.0, rom_neg = 0.0, peak_force = 0.0, tracking = 0.0;
  double csf_sum = 0.0, sparc_sum = 0.0;
  int csf_n = 0, sparc_n = 0, fluctuations = 0;
  const bool any_after_warmup =
      std::any_of(repetitions.begin(), repetitions.end(), [](const auto& r) { return !r.warmup; });
  for (const session::RepetitionReport& r : repetitions) {
    rom_pos = std::max(rom_pos, r.rom_positive_deg);
    rom_neg = std::max(rom_neg, r.rom_negative_deg);
    peak_force = std::max(peak_force, r.peak_force_n);
    tracking = std::max(tracking, r.max_tracking_error_mm);
    fluctuations += r.fluctuations;
    if (r.warmup && any_after_warmup) continue;
    csf_sum += r.constant_speed_fraction;
    ++csf_n;
    for (const double v : r.sparc) {
      if (!std::isfinite(v)) continue;
      sparc_sum += v;
      ++sparc_n;
    }
  }
  const auto mean = [](double sum, int n) {
    return n > 0 ? nlohmann::json(sum / n) : nlohmann::json(nullptr);
  };
  return {
      {"outcome", std::string(outcome)},
      {"profile", std::string(core::to_string(plan.profile))},
      {"motion", std::string(core::to_string(plan.motion))},
      {"amplitude_deg", core::rad_to_deg(plan.amplitude_rad)},
      {"amplitude_neg_deg", core::rad_to_deg(plan.amplitude_neg_rad.value_or(plan.amplitude_rad))},
      {"omega_max_deg_s", core::rad_to_deg(plan.omega_max_rad_s)},
      {"cycles_planned", plan.cycles},
      {"repetitions", static_cast<int>(repetitions.size())},
      {"duration_s", duration_s},
      {"rom_positive_deg", rom_pos},
      {"rom_negative_deg", rom_neg},
      {"peak_force_n", peak_force},
      {"mean_constant_speed_fraction", mean(csf_sum, csf_n)},
      {"mean_sparc", mean(sparc_sum, sparc_n)},
      {"fluctuations", fluctuations},
      {"max_tracking_error_mm", tracking},
      {"safety_events", safety_events},
      {"started_unix_s", session.started_unix_s},
      {"ended_unix_s", ended_unix_s},
      {"started_by", session.started_by},
      {"ramp_s", plan.ramp_s},
      {"hold_s", plan.hold_s},
      {"warmup_cycles", plan.warmup_cycles},
      {"planned_duration_s", planned.duration_s()}};
}

nlohmann::json loop_stats(const control::LoopStats& s) {
  return {{"rate_hz", s.rate_hz},
          {"cycles", s.cycles},
          {"overruns", s.overruns},
          {"jitter_p50_us", s.jitter_p50_us},
          {"jitter_p99_us", s.jitter_p99_us},
          {"jitter_p999_us", s.jitter_p999_us},
          {"jitter_max_us", s.jitter_max_us},
          {"cycle_max_us", s.cycle_max_us}};
}

}  // namespace ankle::json
