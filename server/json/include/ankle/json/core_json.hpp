// JSON documents for core results, in API units (mm, deg). One place defines each
// document so the CLI and the REST API cannot drift apart.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include "ankle/core/kinematics.hpp"
#include "ankle/core/limits.hpp"

namespace ankle::json {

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

}  // namespace ankle::json
