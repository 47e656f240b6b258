#include "ankle/json/assessment_json.hpp"

#include <cmath>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/json/api_input.hpp"

namespace ankle::json {
namespace {

using nlohmann::json;

double round_to(double x, double step) {
  return std::round(x / step) * step;
}

}  // namespace

std::string direction_name(core::Motion motion, int sign) {
  return std::string(core::to_string(core::rom_direction(core::axis_of(motion), sign)));
}

core::AssessmentSpec assessment_from_json(const json& a) {
  if (!a.is_object()) fail(400, "invalid_type", "assessment must be an object", "assessment");
  core::AssessmentSpec s;
  const std::string motion =
      a.contains("motion") ? text(a, "motion", 64, false) : "plantarflexion_dorsiflexion";
  const auto m = core::motion_from_string(motion);
  if (!m)
    fail(422, "out_of_range",
         "motion must be plantarflexion_dorsiflexion, inversion_eversion or adduction_abduction",
         "motion");
  s.motion = *m;
  // Wide bounds here (a number at all); core::Assessment says the device's range in words.
  s.speed_rad_s = core::deg_to_rad(
      number(a, "speed_deg_s", 0.0, 1000.0, false, core::rad_to_deg(s.speed_rad_s)));
  s.torque_threshold_nm =
      number(a, "torque_threshold_nm", 0.0, 1000.0, false, s.torque_threshold_nm);
  if (a.contains("directions") && !a["directions"].is_null()) {
    const auto d = core::assessment_directions_from_string(text(a, "directions", 16, true));
    if (!d)
      fail(422, "out_of_range", "directions must be both, positive or negative", "directions");
    s.directions = *d;
  }
  if (a.contains("max_positive_deg") && !a["max_positive_deg"].is_null())
    s.max_positive_rad = core::deg_to_rad(number(a, "max_positive_deg", 0.0, 90.0, true));
  if (a.contains("max_negative_deg") && !a["max_negative_deg"].is_null())
    s.max_negative_rad = core::deg_to_rad(number(a, "max_negative_deg", 0.0, 90.0, true));
  return s;
}

json assessment_spec(const core::AssessmentSpec& s) {
  const auto optional_deg = [](const std::optional<double>& v) {
    return v ? json(core::rad_to_deg(*v)) : json();
  };
  return {{"motion", core::to_string(s.motion)},
          {"speed_deg_s", core::rad_to_deg(s.speed_rad_s)},
          {"torque_threshold_nm", s.torque_threshold_nm},
          {"directions", core::to_string(s.directions)},
          {"max_positive_deg", optional_deg(s.max_positive_rad)},
          {"max_negative_deg", optional_deg(s.max_negative_rad)}};
}

json direction_result(const core::DirectionResult& r, core::Motion motion) {
  return {{"direction", direction_name(motion, r.sign)},
          {"sign", r.sign},
          {"reached_deg", round_to(core::rad_to_deg(r.reached_rad), 0.01)},
          {"resistance_nm", round_to(r.resistance_nm, 0.01)},
          {"stop", core::to_string(r.stop)}};
}

json assessment_result(const core::AssessmentSpec& spec,
                       const std::vector<core::DirectionResult>& results,
                       const std::array<std::vector<CurvePoint>, 2>& curves,
                       const std::string& outcome) {
  json directions = json::array();
  for (const core::DirectionResult& r : results)
    directions.push_back(direction_result(r, spec.motion));
  json curve_doc = json::object();
  for (int i = 0; i < 2; ++i) {
    if (curves[static_cast<std::size_t>(i)].empty()) continue;
    json points = json::array();
    for (const CurvePoint& p : curves[static_cast<std::size_t>(i)])
      points.push_back(
          {round_to(core::rad_to_deg(p.angle_rad), 0.01), round_to(p.resistance_nm, 0.01)});
    curve_doc[direction_name(spec.motion, i == 0 ? 1 : -1)] = std::move(points);
  }
  return {{"motion", core::to_string(spec.motion)},
          {"torque_threshold_nm", spec.torque_threshold_nm},
          {"speed_deg_s", core::rad_to_deg(spec.speed_rad_s)},
          {"outcome", outcome},
          {"directions", std::move(directions)},
          {"curves", std::move(curve_doc)}};
}

}  // namespace ankle::json
