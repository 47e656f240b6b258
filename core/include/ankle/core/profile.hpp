// Angular-velocity profiles of one excursion (docs/planning.md, paper §2.2): out from 0 to the
// amplitude and back to 0. Every profile is a "rise" over half the excursion, mirrored for
// the return (ω(τ) = −ω(T_e − τ)), with an optional hold at the peak.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace ankle::core {

enum class ProfileKind : std::uint8_t {
  trapezoid,  ///< paper Eq. 8: linear speed ramps ("T-type")
  blended,    ///< paper Eq. 9: cosine speed ramps, continuous acceleration ("optimised T-type")
  sine,       ///< paper Table 1 ("S-type"): θ·sin(πt/T_e); does not start at rest
  scurve,     ///< jerk-limited: trapezoidal acceleration (jerk phases of T_1/4)
  minjerk,    ///< quintic minimum-jerk out and back
};

[[nodiscard]] std::string_view to_string(ProfileKind kind) noexcept;
[[nodiscard]] std::optional<ProfileKind> profile_from_string(std::string_view name) noexcept;

/// Angle and its derivatives at one instant (rad, rad/s, rad/s², rad/s³).
struct MotionState {
  double angle = 0.0;
  double omega = 0.0;
  double accel = 0.0;
  double jerk = 0.0;
};

/// One excursion of a plan, in its own time τ ∈ [0, duration()].
struct Excursion {
  ProfileKind kind = ProfileKind::blended;
  double amplitude_rad = 0.0;  ///< θ > 0; the plan applies the direction sign
  double omega_max_rad_s = 0.0;
  double ramp_s = 0.0;  ///< T_1 (unused by sine)
  double hold_s = 0.0;  ///< rest at the peak

  /// T_e without the hold: 2(θ/ω_m + T_1), or πθ/ω_m for sine.
  [[nodiscard]] double motion_duration_s() const noexcept;
  [[nodiscard]] double duration_s() const noexcept { return motion_duration_s() + hold_s; }
  /// Time of the peak (start of the hold).
  [[nodiscard]] double peak_time_s() const noexcept { return 0.5 * motion_duration_s(); }
  /// State at τ; clamps τ to the excursion. noexcept and allocation-free.
  [[nodiscard]] MotionState evaluate(double tau_s) const noexcept;
};

}  // namespace ankle::core
