#include "ankle/json/control_json.hpp"

#include "ankle/core/units.hpp"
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

nlohmann::json hazard_names(std::uint64_t mask) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t h = 0; h < safety::kHazardCount; ++h)
    if ((mask >> h) & 1U)
      out.push_back(std::string(safety::to_string(static_cast<safety::Hazard>(h))));
  return out;
}

nlohmann::json measured_state(const control::TelemetrySample& s) {
  return {{"t_s", s.t_s},
          {"state", std::string(control::to_string(s.state))},
          {"measured_pose_deg", degrees(s.measured_pose_rad)},
          {"displacement_mm", millimetres(s.actual_displacement_m)},
          {"force_n", s.force_n},
          {"strap_closed", s.strap_closed},
          {"io_known", s.io_known},
          {"buckle_powered", s.buckle_powered},
          {"latched", s.latched},
          {"faults", hazard_names(s.latched_hazards)}};
}

nlohmann::json telemetry(const control::TelemetrySample& s, double sample_unix_s) {
  nlohmann::json j = measured_state(s);
  j.update({{"sample_unix_s", sample_unix_s},
            {"session_id", s.session_id},
            {"plan_t_s", s.plan_t_s},
            {"repetition", s.repetition},
            {"planned_pose_deg", degrees(s.planned_pose_rad)},
            {"planned_rate_deg_s", degrees(s.planned_rate_rad_s)},
            {"measured_rate_deg_s", degrees(s.measured_rate_rad_s)},
            {"commanded_mm", millimetres(s.commanded_displacement_m)},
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
                                                  {"target", core::rad_to_deg(s.active_target)},
                                                  {"stiffness_nm_rad", s.active_stiffness_nm_rad},
                                                  {"energy_j", s.active_energy_j},
                                                  {"passivity_damping", s.passivity_damping}}}});
  return j;
}

nlohmann::json loop_stats(const control::LoopStats& s) {
  return {{"rate_hz", s.rate_hz},
          {"cycles", s.cycles},
          {"overruns", s.overruns},
          {"jitter_p50_us", s.jitter_p50_us},
          {"jitter_p99_us", s.jitter_p99_us},
          {"jitter_p999_us", s.jitter_p999_us},
          {"jitter_max_us", s.jitter_max_us},
          {"cycle_max_us", s.cycle_max_us},
          {"cycle_p50_us", s.cycle_p50_us},
          {"cycle_p99_us", s.cycle_p99_us}};
}

}  // namespace ankle::json
