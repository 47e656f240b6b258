#include "ankle/json/core_json.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "ankle/core/units.hpp"

namespace ankle::json {

double rounded_degrees(double rad) noexcept {
  return std::round(core::rad_to_deg(rad) * 1e6) / 1e6;
}

namespace {
constexpr double kDeg = 180.0 / core::kPi;
}  // namespace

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

nlohmann::json plan_spec(const core::PlanSpec& s) {
  return {{"profile", std::string(core::to_string(s.profile))},
          {"motion", std::string(core::to_string(s.motion))},
          {"amplitude_deg", s.amplitude_rad * kDeg},
          {"amplitude_neg_deg", s.amplitude_neg_rad.value_or(s.amplitude_rad) * kDeg},
          {"omega_max_deg_s", s.omega_max_rad_s * kDeg},
          {"ramp_s", s.ramp_s},
          {"cycles", s.cycles},
          {"hold_s", s.hold_s},
          {"warmup_cycles", s.warmup_cycles},
          {"warmup_start_fraction", s.warmup_start_fraction}};
}

nlohmann::json timed_violations(const std::vector<core::TimedViolation>& list) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& v : list) {
    nlohmann::json item = violation(v.violation);
    item["t_s"] = v.first_t_s;
    out.push_back(std::move(item));
  }
  return out;
}

nlohmann::json metrics(const core::Metrics& m) {
  return {{"duration_s", m.duration_s},
          {"constant_speed_fraction", m.constant_speed_fraction},
          {"peak_accel_deg_s2", m.peak_accel_rad_s2 * kDeg},
          {"peak_jerk_deg_s3", m.peak_jerk_rad_s3 * kDeg},
          {"fluctuations", m.fluctuations},
          {"sparc", m.sparc},
          {"ldlj", m.ldlj},
          {"ankle_misalignment_mm", m.ankle_misalignment_m * 1e3}};
}

nlohmann::json drive_fit(const core::DriveFit& fit, const core::FitOptions& options) {
  nlohmann::json actuators = nlohmann::json::array();
  double max_error = 0.0, max_jump = 0.0, sum_sq = 0.0;
  for (int leg = 0; leg < core::kLegCount; ++leg) {
    const core::ActuatorFit& a = fit.actuators[leg];
    nlohmann::json segments = nlohmann::json::array();
    for (const auto& s : a.segments) {
      std::vector<double> mm(s.coeffs.size());
      for (std::size_t k = 0; k < mm.size(); ++k)
        mm[k] = s.coeffs[k] * 1e3;
      segments.push_back({{"t0", s.t0_s}, {"t1", s.t1_s}, {"coeffs", mm}});
    }
    std::vector<double> jumps_mm(a.jumps_m.size());
    for (std::size_t k = 0; k < jumps_mm.size(); ++k)
      jumps_mm[k] = a.jumps_m[k] * 1e3;
    actuators.push_back({{"leg", leg + 1},
                         {"segments", segments},
                         {"max_error_mm", a.max_error_m * 1e3},
                         {"rms_error_mm", a.rms_error_m * 1e3},
                         {"max_jump_mm", a.max_jump_m * 1e3},
                         {"jumps_mm", jumps_mm}});
    max_error = std::max(max_error, a.max_error_m);
    max_jump = std::max(max_jump, a.max_jump_m);
    sum_sq += a.rms_error_m * a.rms_error_m;
  }
  return {{"span_s", {fit.t_begin_s, fit.t_end_s}},
          {"segments", options.segments},
          {"degree", options.degree},
          {"continuity", options.continuity == core::Continuity::c1 ? "c1" : "none"},
          {"units", "displacement mm, t in s (global plan time)"},
          {"actuators", actuators},
          {"max_error_mm", max_error * 1e3},
          {"rms_error_mm", std::sqrt(sum_sq / core::kLegCount) * 1e3},
          {"max_jump_mm", max_jump * 1e3}};
}

nlohmann::json trajectory_columns(const core::Plan& plan, const core::Kinematics& kinematics,
                                  double rate_hz, std::size_t stride) {
  const core::MotionSeries s = core::sample_plan(plan, rate_hz);
  nlohmann::json t = nlohmann::json::array(), angle = nlohmann::json::array(),
                 omega = nlohmann::json::array(), accel = nlohmann::json::array(),
                 jerk = nlohmann::json::array();
  std::array<nlohmann::json, 3> d, c;
  for (auto& x : d)
    x = nlohmann::json::array();
  for (auto& x : c)
    x = nlohmann::json::array();
  for (std::size_t k = 0; k < s.size(); k += std::max<std::size_t>(1, stride)) {
    t.push_back(s.time(k));
    angle.push_back(s.angle[k] * kDeg);
    omega.push_back(s.omega[k] * kDeg);
    accel.push_back(s.accel[k] * kDeg);
    jerk.push_back(s.jerk[k] * kDeg);
    const core::IkSolution ik = kinematics.inverse(plan.pose(s.angle[k]));
    for (int i = 0; i < 3; ++i) {
      d[i].push_back(ik.displacement_m[i] * 1e3);
      c[i].push_back(ik.ankle_center_m[i] * 1e3);
    }
  }
  return {{"t_s", t},
          {"angle_deg", angle},
          {"omega_deg_s", omega},
          {"accel_deg_s2", accel},
          {"jerk_deg_s3", jerk},
          {"displacement_mm", d},
          {"ankle_center_mm", c}};
}

}  // namespace ankle::json
