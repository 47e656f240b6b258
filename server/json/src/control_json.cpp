#include "ankle/json/control_json.hpp"

#include "ankle/core/units.hpp"

namespace ankle::json {

nlohmann::json safety_event(const safety::SafetyEvent& e) {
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
  return {{"t_s", e.t_s},
          {"kind", std::string(safety::to_string(e.kind))},
          {"value", e.value * scale},
          {"limit", e.limit * scale},
          {"unit", unit},
          {"action", std::string(safety::to_string(e.action))},
          {"leg", e.leg >= 0 ? nlohmann::json(e.leg + 1) : nlohmann::json(nullptr)}};
}

nlohmann::json repetition(const control::RepetitionReport& r) {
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
