#include "ankle/json/core_json.hpp"

#include <nlohmann/json.hpp>
#include <string>

#include "ankle/core/units.hpp"

namespace ankle::json {

nlohmann::json vec3(const core::Vec3& v, double scale) {
  return nlohmann::json::array({v.x() * scale, v.y() * scale, v.z() * scale});
}

nlohmann::json violation(const core::Violation& v) {
  double scale = 1.0;
  switch (core::unit_of(v.limit)) {
    case core::LimitUnit::length_m:
      scale = 1e3;
      break;
    case core::LimitUnit::angle_rad:
    case core::LimitUnit::speed_rad_s:
    case core::LimitUnit::accel_rad_s2:
      scale = core::rad_to_deg(1.0);
      break;
  }
  return {{"limit", std::string(core::to_string(v.limit))},
          {"value", v.value * scale},
          {"max", v.max * scale}};
}

nlohmann::json violations(const core::Violations& list) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& v : list)
    out.push_back(violation(v));
  return out;
}

nlohmann::json ik_result(const core::Pose& pose, const core::IkSolution& ik,
                         const core::Violations& list) {
  return {{"pose_deg", vec3(pose, core::rad_to_deg(1.0))},
          {"lengths_mm", vec3(ik.lengths_m, 1e3)},
          {"displacement_mm", vec3(ik.displacement_m, 1e3)},
          {"ankle_center_mm", vec3(ik.ankle_center_m, 1e3)},
          {"reachable", list.empty()},
          {"violations", violations(list)}};
}

nlohmann::json fk_result(const core::FkResult& fk) {
  return {{"pose_deg", vec3(fk.pose, core::rad_to_deg(1.0))},
          {"iterations", fk.iterations},
          {"residual_mm", fk.residual_m * 1e3}};
}

}  // namespace ankle::json
