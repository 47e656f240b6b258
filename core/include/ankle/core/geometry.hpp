// Mechanism geometry of the 3-UPRU/S ankle robot (docs/kinematics.md) as plain data: joint
// positions, the S-joint centre, the virtual ankle centre and the device limits (stroke, ROM). The
// defaults are the paper's prototype; a device config may replace any of them.
#pragma once

#include <Eigen/Core>
#include <array>

namespace ankle::core {

inline constexpr int kLegCount = 3;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Anatomical range-of-motion limits: one positive magnitude per direction, radians.
struct RomLimits {
  double plantarflexion_rad = 0.0;  ///< +α
  double dorsiflexion_rad = 0.0;    ///< −α
  double inversion_rad = 0.0;       ///< +β
  double eversion_rad = 0.0;        ///< −β
  double adduction_rad = 0.0;       ///< +γ
  double abduction_rad = 0.0;       ///< −γ

  /// Limit in the positive direction of pose axis 0 (α), 1 (β) or 2 (γ).
  [[nodiscard]] double positive_rad(int axis) const noexcept;
  /// Limit in the negative direction of pose axis 0 (α), 1 (β) or 2 (γ), as a magnitude.
  [[nodiscard]] double negative_rad(int axis) const noexcept;
  /// The tighter of the two per direction: how a patient's limits narrow the device's.
  [[nodiscard]] RomLimits narrowed_by(const RomLimits& other) const noexcept;
};

/// Actuator stroke relative to the home length: min_m ≤ d ≤ max_m for every leg.
struct StrokeLimits {
  double min_m = -0.100;
  double max_m = 0.100;
};

/// Everything the kinematics needs, in SI units and the frames of docs/kinematics.md.
struct Geometry {
  std::array<Vec3, kLegCount> base_joints_m;      ///< A_i in the base frame O-XYZ
  std::array<Vec3, kLegCount> platform_joints_m;  ///< B_i in the platform frame o-xyz
  Vec3 s_joint_center_m;                          ///< P: centre of the S joint in O-XYZ
  Vec3 ankle_center_platform_m;                   ///< virtual ankle centre in o-xyz
  StrokeLimits stroke;
  RomLimits rom;

  /// Joints on circles: A_i = R[cos a_i, sin a_i, 0], B_i = r[cos(a_i+φ), sin(a_i+φ), 0],
  /// a_i = (i−1)·120°, P = (0, 0, H). Limits and ankle centre keep their defaults.
  static Geometry from_radii(double base_radius_m, double platform_radius_m,
                             double platform_twist_rad, double s_joint_height_m);

  /// The paper's prototype (docs/kinematics.md table) with the design-target ROM and ±100 mm
  /// stroke.
  static Geometry paper_default();
};

/// Default ROM limits (design targets of docs/kinematics.md).
RomLimits default_rom_limits();

/// Throws std::invalid_argument naming the offending field when the geometry cannot work
/// (coincident joints, S joint not above the base, empty stroke, non-positive ROM).
void validate(const Geometry& geometry);

}  // namespace ankle::core
