// JSON documents for core results, in API units (mm, deg). One place defines each
// document so the CLI and the REST API cannot drift apart.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <vector>

#include "ankle/core/drive_fit.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/plan.hpp"

namespace ankle::json {

/// An angle in degrees as a person configured it: 30, not the 29.999999999999996 that the
/// radians inside give back (rounded to 1e-6°).
[[nodiscard]] double rounded_degrees(double rad) noexcept;

/// Vec3 in SI times `scale` as [x, y, z].
nlohmann::json vec3(const core::Vec3& v, double scale);

/// {"limit": name, "value": .., "max": ..} with value and max in mm, deg, deg/s or deg/s².
nlohmann::json violation(const core::Violation& v);
nlohmann::json violations(const core::Violations& v);

/// The `ankle-plan ik` document.
nlohmann::json ik_result(const core::Pose& pose, const core::IkSolution& ik,
                         const core::Violations& violations);

/// The `ankle-plan fk` document.
nlohmann::json fk_result(const core::FkResult& fk);

/// The plan as the API names it: {"profile","motion","amplitude_deg","amplitude_neg_deg",
/// "omega_max_deg_s","ramp_s","cycles","hold_s","warmup_cycles","warmup_start_fraction"}.
nlohmann::json plan_spec(const core::PlanSpec& spec);

/// Violations over a motion, first one first: {"limit","value","max","t_s"}.
nlohmann::json timed_violations(const std::vector<core::TimedViolation>& list);

/// The `ankle-plan metrics` document (without "violations", which the caller adds).
nlohmann::json metrics(const core::Metrics& m);

/// The `ankle-plan fit` document.
nlohmann::json drive_fit(const core::DriveFit& fit, const core::FitOptions& options);

/// Columns of a sampled trajectory: t_s, angle_deg, omega_deg_s, accel_deg_s2, jerk_deg_s3,
/// displacement_mm (three columns), ankle_center_mm (three columns); every `stride`-th sample.
nlohmann::json trajectory_columns(const core::Plan& plan, const core::Kinematics& kinematics,
                                  double rate_hz, std::size_t stride = 1);

}  // namespace ankle::json
