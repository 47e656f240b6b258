// Drive functions (docs/planning.md, paper §2.3): each actuator's displacement over a time span
// fitted by piecewise polynomials, either independently per stage (the paper's way, with jumps at
// the borders) or continuous in value and first derivative (C1, the default).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "ankle/core/plan.hpp"

namespace ankle::core {

enum class Continuity : std::uint8_t { none, c1 };

struct FitOptions {
  int segments = 6;
  int degree = 2;
  Continuity continuity = Continuity::c1;
  double t_begin_s = 0.0;
  double t_end_s = 0.0;           ///< ≤ t_begin: the first excursion (the paper's half period)
  double fit_rate_hz = 100.0;     ///< samples of the exact IK the fit uses
  double check_rate_hz = 1000.0;  ///< samples the reported errors are measured on
};

/// One polynomial piece: d(t) = Σ coeffs_k·t^k in global plan time t (s), d in m.
struct PolySegment {
  double t0_s = 0.0;
  double t1_s = 0.0;
  std::vector<double> coeffs;  ///< in global t, as paper Eq. 10–12
  std::vector<double> local;  ///< in u = (t − t0)/(t1 − t0): better conditioned, for evaluation
  [[nodiscard]] double evaluate(double t_s) const noexcept;
};

struct ActuatorFit {
  std::vector<PolySegment> segments;
  std::vector<double> jumps_m;  ///< |value step| at each inner border
  double max_error_m = 0.0;     ///< against the exact IK on the check grid
  double rms_error_m = 0.0;
  double max_jump_m = 0.0;
  [[nodiscard]] double evaluate(double t_s) const noexcept;
};

struct DriveFit {
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  std::array<ActuatorFit, kLegCount> actuators;
};

/// Fits the three actuators' displacements of `plan`. Throws std::invalid_argument naming
/// the option (segments, degree, span) when the fit is not well posed.
[[nodiscard]] DriveFit fit_drive_functions(const Plan& plan, const Kinematics& kinematics,
                                           const FitOptions& options = {});

}  // namespace ankle::core
