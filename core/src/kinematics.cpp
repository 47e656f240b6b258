#include "ankle/core/kinematics.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

namespace ankle::core {
namespace {

struct Trig {
  double ca, sa, cb, sb, cg, sg;
  explicit Trig(const Pose& p) noexcept
      : ca(std::cos(p[0])),
        sa(std::sin(p[0])),
        cb(std::cos(p[1])),
        sb(std::sin(p[1])),
        cg(std::cos(p[2])),
        sg(std::sin(p[2])) {}
};

// M = Rz(γ)·Ry(β)·Rx(α) multiplied out (paper Eq. 4): cheaper than three 3×3 products.
Mat3 rotation_from(const Trig& t) noexcept {
  Mat3 m;
  m << t.cg * t.cb, t.cg * t.sb * t.sa - t.sg * t.ca, t.cg * t.sb * t.ca + t.sg * t.sa,  //
      t.sg * t.cb, t.sg * t.sb * t.sa + t.cg * t.ca, t.sg * t.sb * t.ca - t.cg * t.sa,   //
      -t.sb, t.cb * t.sa, t.cb * t.ca;
  return m;
}

}  // namespace

std::string_view to_string(FkStatus status) noexcept {
  switch (status) {
    case FkStatus::converged:
      return "converged";
    case FkStatus::out_of_stroke:
      return "out_of_stroke";
    case FkStatus::not_converged:
      return "not_converged";
    case FkStatus::singular:
      return "singular";
    case FkStatus::left_workspace:
      return "left_workspace";
  }
  return "unknown";
}

Mat3 rotation(const Pose& pose) noexcept {
  return rotation_from(Trig(pose));
}

Kinematics::Kinematics(const Geometry& geometry) : geometry_(geometry) {
  validate(geometry_);
  for (int i = 0; i < kLegCount; ++i) {
    home_lengths_m_[i] =
        (geometry_.platform_joints_m[i] + geometry_.s_joint_center_m - geometry_.base_joints_m[i])
            .norm();
  }
}

IkSolution Kinematics::inverse(const Pose& pose) const noexcept {
  const Mat3 m = rotation(pose);
  IkSolution out;
  for (int i = 0; i < kLegCount; ++i) {
    const Vec3 c = m * geometry_.platform_joints_m[i] + geometry_.s_joint_center_m;
    out.lengths_m[i] = (c - geometry_.base_joints_m[i]).norm();
  }
  out.displacement_m = out.lengths_m - home_lengths_m_;
  out.ankle_center_m = m * geometry_.ankle_center_platform_m + geometry_.s_joint_center_m;
  return out;
}

IkSolution Kinematics::inverse(const Pose& pose, Mat3& jacobian) const noexcept {
  const Trig t(pose);
  const Mat3 m = rotation_from(t);
  // With v = M·B_i: ∂M/∂α·B = M·(e_x × B) (Rx is the rightmost factor),
  // ∂M/∂β·B = (Rz·e_y) × v, ∂M/∂γ·B = e_z × v (Rz is the leftmost factor).
  const Vec3 rz_ey(-t.sg, t.cg, 0.0);
  IkSolution out;
  for (int i = 0; i < kLegCount; ++i) {
    const Vec3& b = geometry_.platform_joints_m[i];
    const Vec3 v = m * b;
    const Vec3 leg = v + geometry_.s_joint_center_m - geometry_.base_joints_m[i];
    const double length = leg.norm();
    out.lengths_m[i] = length;
    // ∂|leg|/∂θ = legᵀ(∂leg/∂θ)/|leg|.
    const Vec3 dv_da = m.col(2) * b.y() - m.col(1) * b.z();
    const Vec3 dv_db = rz_ey.cross(v);
    const Vec3 dv_dg(-v.y(), v.x(), 0.0);
    jacobian(i, 0) = leg.dot(dv_da) / length;
    jacobian(i, 1) = leg.dot(dv_db) / length;
    jacobian(i, 2) = leg.dot(dv_dg) / length;
  }
  out.displacement_m = out.lengths_m - home_lengths_m_;
  out.ankle_center_m = m * geometry_.ankle_center_platform_m + geometry_.s_joint_center_m;
  return out;
}

FkResult Kinematics::forward(const Vec3& displacement_m, const FkOptions& options) const noexcept {
  FkResult result;
  result.pose = options.initial_guess;
  for (int i = 0; i < kLegCount; ++i) {
    const double d = displacement_m[i];
    if (!(d >= geometry_.stroke.min_m && d <= geometry_.stroke.max_m)) {  // NaN fails here too
      result.status = FkStatus::out_of_stroke;
      result.residual_m = std::abs(d);
      return result;
    }
  }
  const Vec3 target = home_lengths_m_ + displacement_m;
  Mat3 jacobian;
  for (int iteration = 0; iteration <= options.max_iterations; ++iteration) {
    const IkSolution ik = inverse(result.pose, jacobian);
    const Vec3 error = ik.lengths_m - target;
    result.residual_m = error.cwiseAbs().maxCoeff();
    result.iterations = iteration;
    if (result.residual_m <= options.tolerance_m) {
      result.status = FkStatus::converged;
      return result;
    }
    if (iteration == options.max_iterations) break;
    const Eigen::PartialPivLU<Mat3> lu(jacobian);
    // A unit-free conditioning test: |det J| relative to the product of its row norms.
    const double scale = jacobian.row(0).norm() * jacobian.row(1).norm() * jacobian.row(2).norm();
    if (!(std::abs(lu.determinant()) > 1e-9 * scale)) {
      result.status = FkStatus::singular;
      return result;
    }
    Vec3 step = lu.solve(error);
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > options.max_step_rad) step *= options.max_step_rad / largest;
    result.pose -= step;
    if (!(result.pose.cwiseAbs().maxCoeff() <= options.max_angle_rad)) {
      result.status = FkStatus::left_workspace;
      return result;
    }
  }
  result.status = FkStatus::not_converged;
  return result;
}

}  // namespace ankle::core
