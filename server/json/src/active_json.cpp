// Active programs as JSON (active_json.hpp).
#include "ankle/json/active_json.hpp"

#include <cmath>
#include <string>

#include "ankle/core/units.hpp"
#include "ankle/json/api_input.hpp"
#include "ankle/json/core_json.hpp"

namespace ankle::json {
namespace {

using nlohmann::json;

double round2(double x) {
  return std::round(x * 100.0) / 100.0;
}

/// An enumerated text field, its names listed in the error.
template <typename Enum, typename Parse>
Enum choice(const json& a, const char* field, Enum fallback, Parse parse, const char* names) {
  if (!a.contains(field) || a[field].is_null()) return fallback;
  const auto v = parse(text(a, field, 64, true));
  if (!v) fail(422, "out_of_range", std::string(field) + " must be " + names, field);
  return *v;
}

// A setting given in degrees, as given: the radians it is kept in gave 30 °/s back as
// 29.999999999999996.
double setting_deg(double rad) {
  return std::round(core::rad_to_deg(rad) * 1e9) / 1e9;
}

double degrees(const json& a, const char* field, double fallback_rad) {
  // Wide bounds here (a number at all); core::ActiveProgram says the patient's range in words.
  return core::deg_to_rad(number(a, field, -1000.0, 1000.0, false, core::rad_to_deg(fallback_rad)));
}

/// `angles_deg`: the isometric angles held in turn, 1 to core::kMaxIsometricAngles of them (the
/// patient's range is core::ActiveProgram's to check, in words). `angle_deg` beside it (as a
/// stored spec has it) must be its first.
void angles_from_json(const json& a, core::IsometricSpec& i) {
  const json& v = a.at("angles_deg");
  if (!v.is_array())
    fail(400, "invalid_type", "angles_deg must be an array of numbers", "angles_deg");
  if (v.empty() || v.size() > static_cast<std::size_t>(core::kMaxIsometricAngles))
    fail(422, "out_of_range",
         "angles_deg must hold 1 to " + std::to_string(core::kMaxIsometricAngles) + " angles",
         "angles_deg");
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (!v[k].is_number() || !std::isfinite(v[k].get<double>()) ||
        std::abs(v[k].get<double>()) > 1000.0)
      fail(400, "invalid_type", "angles_deg must be an array of numbers", "angles_deg");
    const double rad = core::deg_to_rad(v[k].get<double>());
    if (k == 0)
      i.angle_rad = rad;
    else
      i.then_angles_rad[k - 1] = rad;
  }
  i.then_angle_count = static_cast<int>(v.size()) - 1;
  if (a.contains("angle_deg") &&
      std::abs(core::rad_to_deg(degrees(a, "angle_deg", 0.0)) - v[0].get<double>()) > 1e-9)
    fail(422, "out_of_range",
         "angle_deg is the first of angles_deg: give one of them, or the same angle", "angles_deg");
}

void dynamics_from_json(const json& a, core::VirtualDynamics& d) {
  // Wide bounds here; core::check_admittance gives the stability bounds in words.
  d.inertia_kg_m2 = number(a, "inertia_kg_m2", -1e6, 1e6, false, d.inertia_kg_m2);
  d.damping_nm_s_rad = number(a, "damping_nm_s_rad", -1e6, 1e6, false, d.damping_nm_s_rad);
}

void admittance_from_json(const json& a, core::ActiveSpec& s) {
  if (s.kind == core::ActiveKind::isotonic) {
    core::IsotonicSpec& i = s.isotonic;
    dynamics_from_json(a, i.dynamics);
    i.resist_nm = number(a, "resist_nm", -1e6, 1e6, false, i.resist_nm);
    i.positive_rad = degrees(a, "positive_deg", i.positive_rad);
    i.negative_rad = degrees(a, "negative_deg", i.negative_rad);
    i.repetitions = integer(a, "repetitions", -1000, 1000, false, i.repetitions);
    i.duration_s = number(a, "duration_s", -1e6, 1e6, false, i.duration_s);
  } else if (s.kind == core::ActiveKind::assist_as_needed) {
    core::AssistSpec& i = s.assist;
    if (!a.contains("plan")) fail(422, "missing_field", "plan is required", "plan");
    i.plan = plan_from_json(a["plan"]);
    // The motion is the plan's unless given (then they must agree: core says so).
    if (!a.contains("motion")) s.motion = i.plan.motion;
    dynamics_from_json(a, i.dynamics);
    i.min_stiffness_nm_rad =
        number(a, "min_stiffness_nm_rad", -1e6, 1e6, false, i.min_stiffness_nm_rad);
    i.max_stiffness_nm_rad =
        number(a, "max_stiffness_nm_rad", -1e6, 1e6, false, i.max_stiffness_nm_rad);
    i.adapt_per_s = number(a, "adapt_per_s", -1e6, 1e6, false, i.adapt_per_s);
    i.behind_rad = degrees(a, "behind_deg", i.behind_rad);
  } else {
    core::ActiveRomSpec& i = s.rom;
    dynamics_from_json(a, i.dynamics);
    i.attempt_s = number(a, "attempt_s", -1e6, 1e6, false, i.attempt_s);
    i.directions = choice(a, "directions", i.directions, core::assessment_directions_from_string,
                          "both, positive or negative");
  }
}

// The range of an isotonic or isokinetic program, with the same names in both.
json range_fields(double positive_rad, double negative_rad, int repetitions) {
  return {{"positive_deg", setting_deg(positive_rad)},
          {"negative_deg", setting_deg(negative_rad)},
          {"repetitions", repetitions}};
}

// The settings of the admittance programs, each kind's beside its virtual dynamics.
json admittance_spec(const core::ActiveSpec& s) {
  const auto dynamics = [](const core::VirtualDynamics& d) {
    return json{{"inertia_kg_m2", d.inertia_kg_m2}, {"damping_nm_s_rad", d.damping_nm_s_rad}};
  };
  json j;
  if (s.kind == core::ActiveKind::isotonic) {
    const core::IsotonicSpec& i = s.isotonic;
    j = dynamics(i.dynamics);
    j.update(range_fields(i.positive_rad, i.negative_rad, i.repetitions));
    j.update({{"resist_nm", i.resist_nm}, {"duration_s", i.duration_s}});
  } else if (s.kind == core::ActiveKind::assist_as_needed) {
    const core::AssistSpec& i = s.assist;
    j = dynamics(i.dynamics);
    j.update({{"plan", plan_spec(i.plan)},
              {"behind_deg", setting_deg(i.behind_rad)},
              {"min_stiffness_nm_rad", i.min_stiffness_nm_rad},
              {"max_stiffness_nm_rad", i.max_stiffness_nm_rad},
              {"adapt_per_s", i.adapt_per_s}});
  } else {
    const core::ActiveRomSpec& i = s.rom;
    j = dynamics(i.dynamics);
    j.update({{"attempt_s", i.attempt_s}, {"directions", core::to_string(i.directions)}});
  }
  return j;
}

}  // namespace

core::ActiveSpec active_from_json(const json& a) {
  if (!a.is_object()) fail(400, "invalid_type", "active must be an object", "active");
  core::ActiveSpec s;
  if (!a.contains("mode")) fail(422, "missing_field", "mode is required", "mode");
  s.kind = choice(a, "mode", s.kind, core::active_kind_from_string,
                  "isometric, isokinetic, isotonic, assist_as_needed or active_rom");
  s.motion = choice(a, "motion", s.motion, core::motion_from_string,
                    "plantarflexion_dorsiflexion, inversion_eversion or adduction_abduction");
  s.side = choice(a, "side", s.side, core::side_from_string, "left, right or unknown");
  s.torque_limit_nm = number(a, "torque_limit_nm", -1e6, 1e6, false, s.torque_limit_nm);
  s.spasm_rate_nm_s = number(a, "spasm_rate_nm_s", -1e6, 1e6, false, s.spasm_rate_nm_s);
  s.torque.cutoff_hz = number(a, "torque_cutoff_hz", -1e6, 1e6, false, s.torque.cutoff_hz);
  if (core::is_admittance(s.kind)) {
    admittance_from_json(a, s);
  } else if (s.kind == core::ActiveKind::isometric) {
    core::IsometricSpec& i = s.isometric;
    if (a.contains("angles_deg"))
      angles_from_json(a, i);
    else
      i.angle_rad = degrees(a, "angle_deg", i.angle_rad);
    i.contractions_per_direction =
        integer(a, "contractions_per_direction", -1000, 1000, false, i.contractions_per_direction);
    i.contraction_s = number(a, "contraction_s", -1e6, 1e6, false, i.contraction_s);
    i.rest_s = number(a, "rest_s", -1e6, 1e6, false, i.rest_s);
    i.directions = choice(a, "directions", i.directions, core::assessment_directions_from_string,
                          "both, positive or negative");
  } else {
    core::IsokineticSpec& k = s.isokinetic;
    k.speed_rad_s = degrees(a, "speed_deg_s", k.speed_rad_s);
    k.positive_rad = degrees(a, "positive_deg", k.positive_rad);
    k.negative_rad = degrees(a, "negative_deg", k.negative_rad);
    k.repetitions = integer(a, "repetitions", -1000, 1000, false, k.repetitions);
    k.rest_s = number(a, "rest_s", -1e6, 1e6, false, k.rest_s);
    k.positive_stroke = choice(a, "positive_stroke", k.positive_stroke,
                               core::contraction_from_string, "concentric or eccentric");
    k.negative_stroke = choice(a, "negative_stroke", k.negative_stroke,
                               core::contraction_from_string, "concentric or eccentric");
  }
  return s;
}

json active_spec(const core::ActiveSpec& s) {
  json j = {{"mode", core::to_string(s.kind)},      {"motion", core::to_string(s.motion)},
            {"side", core::to_string(s.side)},      {"torque_limit_nm", s.torque_limit_nm},
            {"spasm_rate_nm_s", s.spasm_rate_nm_s}, {"torque_cutoff_hz", s.torque.cutoff_hz}};
  if (core::is_admittance(s.kind)) {
    j.update(admittance_spec(s));
  } else if (s.kind == core::ActiveKind::isometric) {
    const core::IsometricSpec& i = s.isometric;
    json angles = json::array();
    for (int k = 0; k < i.angle_count(); ++k)
      angles.push_back(setting_deg(i.angle(k)));
    j.update({{"angle_deg", setting_deg(i.angle_rad)},
              {"angles_deg", std::move(angles)},
              {"contractions_per_direction", i.contractions_per_direction},
              {"contraction_s", i.contraction_s},
              {"rest_s", i.rest_s},
              {"directions", core::to_string(i.directions)}});
  } else {
    const core::IsokineticSpec& k = s.isokinetic;
    j.update(range_fields(k.positive_rad, k.negative_rad, k.repetitions));
    j.update({{"speed_deg_s", setting_deg(k.speed_rad_s)},
              {"rest_s", k.rest_s},
              {"positive_stroke", core::to_string(k.positive_stroke)},
              {"negative_stroke", core::to_string(k.negative_stroke)}});
  }
  return j;
}

json active_result(const core::ActiveResult& r) {
  json j = {{"mode", core::to_string(r.kind)},
            {"index", r.index},
            {"sign", r.sign},
            {"peak_nm", round2(r.peak_nm)},
            {"mean_nm", round2(r.mean_nm)},
            {"duration_s", round2(r.duration_s)},
            {"at_device_limit", r.at_device_limit}};
  if (core::is_admittance(r.kind)) j["passivity_stop"] = r.passivity_stop;
  if (r.kind == core::ActiveKind::isotonic) {
    j["furthest_deg"] = round2(core::rad_to_deg(r.angle_rad));
    j["work_j"] = round2(r.work_j);
    j["mean_power_w"] = round2(r.mean_power_w);
    j["mean_speed_deg_s"] = round2(core::rad_to_deg(r.mean_speed_rad_s));
    j["predicted_speed_deg_s"] = round2(core::rad_to_deg(r.predicted_speed_rad_s));
  } else if (r.kind == core::ActiveKind::assist_as_needed) {
    j["patient_work_j"] = round2(r.work_j);
    j["robot_work_j"] = round2(r.robot_work_j);
    j["patient_share"] = round2(r.patient_share);
    j["tracking_rms_deg"] = round2(core::rad_to_deg(r.tracking_rms_rad));
    j["tracking_max_deg"] = round2(core::rad_to_deg(r.angle_error_rad));
    j["stiffness_min_nm_rad"] = round2(r.stiffness_min_nm_rad);
    j["stiffness_mean_nm_rad"] = round2(r.stiffness_mean_nm_rad);
    j["stiffness_max_nm_rad"] = round2(r.stiffness_max_nm_rad);
  } else if (r.kind == core::ActiveKind::active_rom) {
    j["active_rom_deg"] = round2(core::rad_to_deg(r.angle_rad));
    j["passive_rom_deg"] = round2(core::rad_to_deg(r.passive_rom_rad));
  } else if (r.kind == core::ActiveKind::isometric) {
    j["time_to_peak_s"] = round2(r.time_to_peak_s);
    j["angle_deg"] = round2(core::rad_to_deg(r.angle_rad));
    j["angle_error_deg"] = round2(core::rad_to_deg(r.angle_error_rad));
  } else {
    j["contraction"] = core::to_string(r.contraction);
    j["peak_angle_deg"] = round2(core::rad_to_deg(r.angle_rad));
    j["work_j"] = round2(r.work_j);
    j["mean_power_w"] = round2(r.mean_power_w);
    j["mean_speed_deg_s"] = round2(core::rad_to_deg(r.mean_speed_rad_s));
  }
  return j;
}

core::ActiveResult active_result_from_doc(const json& d) {
  core::ActiveResult r;
  r.kind = core::active_kind_from_string(d.at("mode").get<std::string>())
               .value_or(core::ActiveKind::isometric);
  r.index = d.at("index").get<int>();
  r.sign = d.at("sign").get<int>();
  r.peak_nm = d.at("peak_nm").get<double>();
  r.mean_nm = d.at("mean_nm").get<double>();
  r.duration_s = d.at("duration_s").get<double>();
  r.at_device_limit = d.at("at_device_limit").get<bool>();
  if (core::is_admittance(r.kind)) r.passivity_stop = d.value("passivity_stop", false);
  const auto deg = [&d](const char* key) { return core::deg_to_rad(d.at(key).get<double>()); };
  if (r.kind == core::ActiveKind::isotonic) {
    r.angle_rad = deg("furthest_deg");
    r.work_j = d.at("work_j").get<double>();
    r.mean_power_w = d.at("mean_power_w").get<double>();
    r.mean_speed_rad_s = deg("mean_speed_deg_s");
    r.predicted_speed_rad_s = deg("predicted_speed_deg_s");
  } else if (r.kind == core::ActiveKind::assist_as_needed) {
    r.work_j = d.at("patient_work_j").get<double>();
    r.robot_work_j = d.at("robot_work_j").get<double>();
    r.patient_share = d.at("patient_share").get<double>();
    r.tracking_rms_rad = deg("tracking_rms_deg");
    r.angle_error_rad = deg("tracking_max_deg");
    r.stiffness_min_nm_rad = d.at("stiffness_min_nm_rad").get<double>();
    r.stiffness_mean_nm_rad = d.at("stiffness_mean_nm_rad").get<double>();
    r.stiffness_max_nm_rad = d.at("stiffness_max_nm_rad").get<double>();
  } else if (r.kind == core::ActiveKind::active_rom) {
    r.angle_rad = deg("active_rom_deg");
    r.passive_rom_rad = deg("passive_rom_deg");
  } else if (r.kind == core::ActiveKind::isometric) {
    r.time_to_peak_s = d.at("time_to_peak_s").get<double>();
    r.angle_rad = core::deg_to_rad(d.at("angle_deg").get<double>());
    r.angle_error_rad = core::deg_to_rad(d.at("angle_error_deg").get<double>());
  } else {
    r.contraction = core::contraction_from_string(d.at("contraction").get<std::string>())
                        .value_or(core::Contraction::concentric);
    r.angle_rad = core::deg_to_rad(d.at("peak_angle_deg").get<double>());
    r.work_j = d.at("work_j").get<double>();
    r.mean_power_w = d.at("mean_power_w").get<double>();
    r.mean_speed_rad_s = core::deg_to_rad(d.at("mean_speed_deg_s").get<double>());
  }
  return r;
}

json active_curve(const session::ActiveCurve& curve) {
  json out = json::array();
  for (const session::ActiveCurvePoint& p : curve)
    out.push_back({{"t_s", round2(p.t_s)},
                   {"angle_deg", round2(p.angle_deg)},
                   {"torque_nm", round2(p.torque_nm)}});
  return out;
}

session::ActiveCurve active_curve_from_doc(const json& doc) {
  session::ActiveCurve out;
  out.reserve(doc.size());
  for (const json& p : doc)
    out.push_back({p.at("t_s").get<double>(), p.at("angle_deg").get<double>(),
                   p.at("torque_nm").get<double>()});
  return out;
}

json active_summary(const session::ActiveSummary& summary) {
  const auto direction = [](const session::DirectionSummary& d) {
    return json{{"count", d.count},
                {"best_peak_nm", round2(d.best_peak_nm)},
                {"work_j", round2(d.work_j)},
                {"at_device_limit", d.at_device_limit}};
  };
  json ratio = nullptr;
  if (summary.agonist_antagonist_ratio) ratio = round2(*summary.agonist_antagonist_ratio);
  return {{"positive", direction(summary.positive)},
          {"negative", direction(summary.negative)},
          {"agonist_antagonist_ratio", ratio}};
}

}  // namespace ankle::json
