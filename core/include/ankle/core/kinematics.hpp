// Inverse and forward kinematics of the 3-UPRU/S mechanism (docs/kinematics.md, paper Eq. 1–7).
// Hot paths are noexcept and allocation-free (fixed-size Eigen types), so the control
// loop may call them every cycle.
#pragma once

#include <cstdint>
#include <string_view>

#include "ankle/core/geometry.hpp"

namespace ankle::core {

/// Orientation as Z-Y-X Euler angles (α, β, γ) in rad: α plantarflexion(+)/dorsiflexion(−)
/// about X, β inversion(+)/eversion(−) about Y, γ adduction(+)/abduction(−) about Z.
using Pose = Vec3;

/// M = Rz(γ)·Ry(β)·Rx(α) (paper Eq. 4).
[[nodiscard]] Mat3 rotation(const Pose& pose) noexcept;

struct IkSolution {
  Vec3 lengths_m;       ///< L_i = |M·B_i + P − A_i|
  Vec3 displacement_m;  ///< d_i = L_i − L0_i, what the drives are commanded
  Vec3 ankle_center_m;  ///< virtual ankle centre in the base frame
};

enum class FkStatus : std::uint8_t {
  converged,      ///< residual ≤ tolerance
  out_of_stroke,  ///< a displacement lies outside the stroke limits: no iteration tried
  not_converged,  ///< iteration budget spent (the lengths have no pose near the workspace)
  singular,       ///< the Jacobian lost rank on the way
  left_workspace  ///< the iterate left the mechanical range (|angle| > max_angle_rad)
};
[[nodiscard]] std::string_view to_string(FkStatus status) noexcept;

struct FkOptions {
  double tolerance_m = 1e-12;  ///< max |L_i(pose) − L_i,target|; 1e-9 mm
  int max_iterations = 40;
  Pose initial_guess = Pose::Zero();
  double max_step_rad = 0.3;   ///< Newton steps are clipped to this (robustness far from home)
  double max_angle_rad = 1.2;  ///< beyond this no physical pose exists for this mechanism
};

struct FkResult {
  FkStatus status = FkStatus::not_converged;
  Pose pose = Pose::Zero();
  int iterations = 0;
  double residual_m = 0.0;
  [[nodiscard]] bool ok() const noexcept { return status == FkStatus::converged; }
};

/// Kinematics of one mechanism. Construct once (validates the geometry, throws
/// std::invalid_argument on a bad one), then call the noexcept methods from any thread.
class Kinematics {
 public:
  explicit Kinematics(const Geometry& geometry);

  [[nodiscard]] const Geometry& geometry() const noexcept { return geometry_; }
  /// L0_i: leg lengths at the home pose (0, 0, 0).
  [[nodiscard]] const Vec3& home_lengths_m() const noexcept { return home_lengths_m_; }

  [[nodiscard]] IkSolution inverse(const Pose& pose) const noexcept;
  /// IK plus the analytic Jacobian J(i, j) = ∂L_i/∂pose_j (m/rad).
  [[nodiscard]] IkSolution inverse(const Pose& pose, Mat3& jacobian) const noexcept;
  /// Pose from displacements by Newton's method on the IK with the analytic Jacobian.
  [[nodiscard]] FkResult forward(const Vec3& displacement_m,
                                 const FkOptions& options = {}) const noexcept;

 private:
  Geometry geometry_;
  Vec3 home_lengths_m_;
};

}  // namespace ankle::core
