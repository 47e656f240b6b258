// The admittance, its stability bounds and its passivity observer (admittance.hpp).
#include "ankle/core/admittance.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "ankle/core/bound_words.hpp"
#include "ankle/core/plan.hpp"

namespace ankle::core {
namespace {

/// The heaviest and most damped a virtual ankle may feel: beyond these the foot barely moves
/// for any push a patient can give (a 60 N·m push accelerates 20 kg·m² at 3 rad/s²).
constexpr double kMaxInertiaKgM2 = 20.0;
constexpr double kMaxDampingNmSRad = 100.0;
constexpr double kMaxResistNm = 60.0;

std::string at_least(double bound, const char* unit, const char* why) {
  std::ostringstream s;
  s.precision(3);
  s << "must be at least " << shown_bound(bound, true, 3) << unit << " (" << why << ")";
  return s.str();
}

double sign_of(double x) noexcept {
  return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

}  // namespace

double AdmittanceLimits::max_stiffness_nm_rad(double inertia_kg_m2) const noexcept {
  const double omega_max = 0.1 * sample_hz;
  return std::min(kMaxVirtualStiffnessNmRad, inertia_kg_m2 * omega_max * omega_max);
}

double AdmittanceLimits::damping_bound_nm_s_rad(double inertia_kg_m2) const noexcept {
  return std::max(
      min_damping_nm_s_rad,
      2.0 * kMinDampingRatio * std::sqrt(patient_stiffness_nm_rad * std::max(inertia_kg_m2, 0.0)));
}

AdmittanceLimits admittance_limits(double sample_hz, double cutoff_hz,
                                   double patient_stiffness_nm_rad) noexcept {
  // The patient's stiffness k_p reaches the virtual dynamics lagged by the filter and the loop:
  // k_p·θ(t − lag) ≈ k_p·θ − k_p·lag·θ̇, a negative damping k_p·lag (first-order Padé, valid while
  // the coupled mode ω_n = √(k_p/M) stays below 1/(2·lag)). Hence B ≥ 2·k_p·lag (twice the
  // negative damping) and M ≥ 4·k_p·lag² (ω_n·lag ≤ 1/2). docs/training-modes.md derives it.
  AdmittanceLimits l;
  l.sample_hz = sample_hz;
  l.patient_stiffness_nm_rad = patient_stiffness_nm_rad;
  l.lag_s = std::sqrt(2.0) / (2.0 * kPi * cutoff_hz) + 2.0 / sample_hz;
  // The acceleration bound is a rate limiter inside the loop: a ringing it clips gains lag and
  // can sustain itself. Kept linear for a ringing of kRingingBoundRad on the stiffest patient:
  // A·ω_n² ≤ a, i.e. M ≥ k_p·A/a.
  l.min_inertia_kg_m2 =
      std::max(4.0 * patient_stiffness_nm_rad * l.lag_s * l.lag_s,
               patient_stiffness_nm_rad * kRingingBoundRad / kAdmittanceAccelRadS2);
  l.min_damping_nm_s_rad = 2.0 * patient_stiffness_nm_rad * l.lag_s;
  return l;
}

void check_admittance(const AdmittanceParameters& p, const AdmittanceLimits& limits) {
  if (!(p.inertia_kg_m2 >= limits.min_inertia_kg_m2))
    throw PlanError("inertia_kg_m2",
                    at_least(limits.min_inertia_kg_m2, " kg·m²",
                             "lighter, the coupling with a stiff ankle through the torque filter "
                             "and the loop's lag oscillates"));
  if (!(p.inertia_kg_m2 <= kMaxInertiaKgM2))
    throw PlanError("inertia_kg_m2",
                    between_words(limits.min_inertia_kg_m2, kMaxInertiaKgM2, " kg·m²"));
  const double b_min = limits.damping_bound_nm_s_rad(p.inertia_kg_m2);
  if (!(p.damping_nm_s_rad >= b_min))
    throw PlanError("damping_nm_s_rad",
                    at_least(b_min, " N·m·s/rad at this inertia",
                             "less, a stiff ankle's lagged stiffness undamps the coupling or its "
                             "ringing outlasts 2 s"));
  if (!(p.damping_nm_s_rad <= kMaxDampingNmSRad))
    throw PlanError("damping_nm_s_rad", between_words(b_min, kMaxDampingNmSRad, " N·m·s/rad"));
  const double k_max = limits.max_stiffness_nm_rad(p.inertia_kg_m2);
  if (!(p.stiffness_nm_rad >= 0.0 && p.stiffness_nm_rad <= k_max))
    throw PlanError("stiffness_nm_rad",
                    between_words(0.0, k_max,
                                  " N·m/rad at this inertia and loop rate (its mode must "
                                  "stay below a tenth of the loop rate)"));
  if (!(p.resist_nm >= 0.0 && p.resist_nm <= kMaxResistNm))
    throw PlanError("resist_nm", between_words(0.0, kMaxResistNm, " N·m"));
  if (!(p.wall_negative_rad <= 0.0 && p.wall_positive_rad >= 0.0))
    throw PlanError("walls", "the virtual walls must lie either side of neutral");
}

void Admittance::reset(double angle_rad) noexcept {
  state_ = {std::clamp(angle_rad, p_.wall_negative_rad, p_.wall_positive_rad), 0.0, 0.0, 0.0};
  at_wall_ = false;
}

const MotionState& Admittance::step(double torque_nm, double reference_rad, double dt_s,
                                    double extra_damping_nm_s_rad) noexcept {
  if (!(dt_s > 0.0)) {
    state_.accel = 0.0;
    return state_;
  }
  const double omega0 = state_.omega;
  const double theta0 = state_.angle;
  double net = torque_nm - p_.stiffness_nm_rad * (theta0 - reference_rad);
  if (p_.resist_nm > 0.0) {
    if (omega0 == 0.0) {
      // The dead band: at rest the resistance holds up to its value, beyond it only the excess
      // moves the foot.
      net = std::abs(net) <= p_.resist_nm ? 0.0 : net - p_.resist_nm * sign_of(net);
    } else {
      net -= p_.resist_nm * sign_of(omega0);
    }
  }
  const double m = p_.inertia_kg_m2;
  const double b = p_.damping_nm_s_rad + std::max(extra_damping_nm_s_rad, 0.0);
  // Semi-implicit: the damping implicit (stable for any B/M), the spring from the last angle.
  double omega = (omega0 + dt_s * net / m) / (1.0 + dt_s * b / m);
  // A resistance stops the motion; it never reverses it.
  if (p_.resist_nm > 0.0 && omega0 != 0.0 && sign_of(omega) != sign_of(omega0)) omega = 0.0;
  const double dv = p_.accel_limit_rad_s2 * dt_s;
  omega = std::clamp(omega, omega0 - dv, omega0 + dv);
  omega = std::clamp(omega, -p_.speed_limit_rad_s, p_.speed_limit_rad_s);
  // Towards a wall no faster than braking at the acceleration bound stops at it.
  // The discrete braking curve: from n·a·dt + ε the steps n·a·dt + ε, …, ε, 0 travel
  // dt·((n+1)·ε + a·dt·n(n+1)/2); the fastest that stops within the room, no step above a·dt.
  const double room =
      std::max(omega > 0.0 ? p_.wall_positive_rad - theta0 : theta0 - p_.wall_negative_rad, 0.0);
  const double step_dv = p_.accel_limit_rad_s2 * dt_s;
  const double n = std::floor(std::sqrt(0.25 + 2.0 * room / (step_dv * dt_s)) - 0.5);
  const double left = room - step_dv * dt_s * n * (n + 1.0) / 2.0;
  const double brake = n * step_dv + std::clamp(left / ((n + 1.0) * dt_s), 0.0, step_dv);
  if (std::abs(omega) > brake) omega = sign_of(omega) * brake;
  double theta = theta0 + omega * dt_s;
  at_wall_ = false;
  if (theta >= p_.wall_positive_rad || theta <= p_.wall_negative_rad) {
    // Onto the wall this step at the speed that lands there (no jolt), still from the next.
    theta = std::clamp(theta, p_.wall_negative_rad, p_.wall_positive_rad);
    omega = (theta - theta0) / dt_s;
    at_wall_ = true;
  }
  state_ = {theta, omega, (omega - omega0) / dt_s, 0.0};
  return state_;
}

PassivityObserver::Verdict PassivityObserver::step(double patient_torque_nm, double rate_rad_s,
                                                   double reference_power_w, double dt_s,
                                                   double max_damping_nm_s_rad) noexcept {
  energy_j_ += (patient_torque_nm * rate_rad_s + reference_power_w) * dt_s;
  Verdict v;
  v.energy_j = energy_j_;
  const double deficit = -energy_j_ - tolerance_j_;
  if (deficit > 0.0) {
    v.beyond_tolerance = true;
    const double w2 = rate_rad_s * rate_rad_s;
    // Ryu and Hannaford's passivity controller: the damping that dissipates the deficit in one
    // step at the present rate.
    v.extra_damping_nm_s_rad =
        w2 > 1e-12 ? std::min(max_damping_nm_s_rad, deficit / (dt_s * w2)) : max_damping_nm_s_rad;
  }
  v.stop = -energy_j_ > stop_j_;
  return v;
}

}  // namespace ankle::core
