// The yardstick of bench/bench_kinematics.cpp: a minimal stand-alone inverse kinematics of the
// same geometry that computes only the three leg lengths, from the 6 sines and cosines of the
// pose and 3 square roots, and nothing else (no Eigen, no ankle centre, no displacements). The
// project's kinematics is measured against it in the same run, so that the ratio, not a
// machine's nanoseconds, says how close to minimal it is (bench/README.md).
// The six values come from three glibc sincos calls: g++ -O2 makes that of six sin/cos calls
// by itself, clang 14 does not (six calls cost it 1.7× three sincos), and a yardstick must be
// the fast one whichever compiler builds it.
#pragma once

#include <array>
#include <cmath>

#include "ankle/core/geometry.hpp"

namespace ankle::bench {

class ReferenceIk {
 public:
  explicit ReferenceIk(const core::Geometry& geometry) noexcept {
    for (int i = 0; i < core::kLegCount; ++i) {
      for (int k = 0; k < 3; ++k) {
        const auto leg = static_cast<std::size_t>(i);
        const auto axis = static_cast<std::size_t>(k);
        platform_[leg][axis] = geometry.platform_joints_m[leg][k];
        offset_[leg][axis] = geometry.s_joint_center_m[k] - geometry.base_joints_m[leg][k];
      }
    }
  }

  /// L_i = |M·B_i + P − A_i| with M = Rz(γ)·Ry(β)·Rx(α).
  [[nodiscard]] std::array<double, 3> lengths_m(double alpha, double beta,
                                                double gamma) const noexcept {
    double sa = 0.0, ca = 0.0, sb = 0.0, cb = 0.0, sg = 0.0, cg = 0.0;
    ::sincos(alpha, &sa, &ca);
    ::sincos(beta, &sb, &cb);
    ::sincos(gamma, &sg, &cg);
    const double m[3][3] = {{cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa},
                            {sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa},
                            {-sb, cb * sa, cb * ca}};
    std::array<double, 3> out{};
    for (std::size_t i = 0; i < 3; ++i) {
      const auto& b = platform_[i];
      double sum = 0.0;
      for (std::size_t r = 0; r < 3; ++r) {
        const double c = m[r][0] * b[0] + m[r][1] * b[1] + m[r][2] * b[2] + offset_[i][r];
        sum += c * c;
      }
      out[i] = std::sqrt(sum);
    }
    return out;
  }

 private:
  std::array<std::array<double, 3>, 3> platform_{};  // B_i
  std::array<std::array<double, 3>, 3> offset_{};    // P − A_i
};

}  // namespace ankle::bench
