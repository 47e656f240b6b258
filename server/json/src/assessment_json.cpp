#include "ankle/json/assessment_json.hpp"

#include <cmath>
#include <stdexcept>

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
  s.motion = motion_field(a);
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

namespace {

store::AssessmentDirection direction_record(const core::DirectionResult& r) {
  return {r.sign, round_to(core::rad_to_deg(r.reached_rad), 0.01), round_to(r.resistance_nm, 0.01),
          r.stop};
}

json direction_json(const store::AssessmentDirection& d, core::Motion motion) {
  return {{"direction", direction_name(motion, d.sign)},
          {"sign", d.sign},
          {"reached_deg", d.reached_deg},
          {"resistance_nm", d.resistance_nm},
          {"stop", core::to_string(d.stop)}};
}

core::AssessmentStop stop_from_string(const std::string& name) {
  for (const core::AssessmentStop s :
       {core::AssessmentStop::torque_threshold, core::AssessmentStop::range_end})
    if (core::to_string(s) == name) return s;
  throw std::invalid_argument("unknown assessment stop '" + name + "'");
}

}  // namespace

json direction_result(const core::DirectionResult& r, core::Motion motion) {
  return direction_json(direction_record(r), motion);
}

store::AssessmentResult assessment_record(const core::AssessmentSpec& spec,
                                          const std::vector<core::DirectionResult>& results,
                                          const std::array<std::vector<CurvePoint>, 2>& curves,
                                          control::SessionState outcome) {
  store::AssessmentResult r;
  r.motion = spec.motion;
  r.torque_threshold_nm = spec.torque_threshold_nm;
  r.speed_deg_s = core::rad_to_deg(spec.speed_rad_s);
  r.outcome = store::session_state(outcome);
  for (const core::DirectionResult& d : results)
    r.directions.push_back(direction_record(d));
  for (std::size_t i = 0; i < 2; ++i)
    for (const CurvePoint& p : curves[i])
      r.curves[i].push_back(
          {round_to(core::rad_to_deg(p.angle_rad), 0.01), round_to(p.resistance_nm, 0.01)});
  return r;
}

json assessment_result(const store::AssessmentResult& r) {
  json directions = json::array();
  for (const store::AssessmentDirection& d : r.directions)
    directions.push_back(direction_json(d, r.motion));
  json curve_doc = json::object();
  for (std::size_t i = 0; i < 2; ++i) {
    if (r.curves[i].empty()) continue;
    json points = json::array();
    for (const store::CurvePointDeg& p : r.curves[i])
      points.push_back({p.angle_deg, p.resistance_nm});
    curve_doc[direction_name(r.motion, i == 0 ? 1 : -1)] = std::move(points);
  }
  return {{"motion", core::to_string(r.motion)}, {"torque_threshold_nm", r.torque_threshold_nm},
          {"speed_deg_s", r.speed_deg_s},        {"outcome", store::to_string(r.outcome)},
          {"directions", std::move(directions)}, {"curves", std::move(curve_doc)}};
}

store::AssessmentResult assessment_result_from_doc(const json& doc) {
  store::AssessmentResult r;
  const auto motion = core::motion_from_string(doc.at("motion").get<std::string>());
  if (!motion) throw std::invalid_argument("unknown motion in an assessment result");
  r.motion = *motion;
  r.torque_threshold_nm = doc.at("torque_threshold_nm").get<double>();
  r.speed_deg_s = doc.at("speed_deg_s").get<double>();
  const auto outcome = store::session_state_from_string(doc.at("outcome").get<std::string>());
  if (!outcome) throw std::invalid_argument("unknown outcome in an assessment result");
  r.outcome = *outcome;
  for (const json& d : doc.at("directions"))
    r.directions.push_back({d.at("sign").get<int>(), d.at("reached_deg").get<double>(),
                            d.at("resistance_nm").get<double>(),
                            stop_from_string(d.at("stop").get<std::string>())});
  const json& curves = doc.at("curves");
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string name = direction_name(r.motion, i == 0 ? 1 : -1);
    if (!curves.contains(name)) continue;
    for (const json& p : curves[name])
      r.curves[i].push_back({p.at(0).get<double>(), p.at(1).get<double>()});
  }
  return r;
}

store::AssessmentResult assessment_result_from_sample(const json& sample) {
  const auto motion = core::motion_from_string(sample.at("motion").get<std::string>());
  if (!motion) throw std::invalid_argument("unknown motion in an assessment sample");
  json directions = json::array();
  for (const json& d : sample.at("directions")) {
    // The sample names each direction (server/dds's idl_mapping.cpp), the document signs it.
    const std::string name = d.at("direction").get<std::string>();
    const int sign = name == direction_name(*motion, 1) ? 1 : -1;
    directions.push_back({{"sign", sign},
                          {"reached_deg", d.at("reached_deg")},
                          {"resistance_nm", d.at("resistance_nm")},
                          {"stop", d.at("stop")}});
  }
  return assessment_result_from_doc({{"motion", sample.at("motion")},
                                     {"torque_threshold_nm", sample.at("torque_threshold_nm")},
                                     {"speed_deg_s", sample.at("speed_deg_s")},
                                     {"outcome", sample.at("outcome")},
                                     {"directions", std::move(directions)},
                                     {"curves", sample.value("curves", json::object())}});
}

}  // namespace ankle::json
