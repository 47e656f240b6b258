#include "ankle/core/plan.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "ankle/core/units.hpp"

namespace ankle::core {
namespace {

constexpr std::array<std::string_view, 3> kMotionNames = {
    "plantarflexion_dorsiflexion", "inversion_eversion", "adduction_abduction"};

constexpr int kMaxCycles = 10000;
constexpr double kMaxHoldS = 600.0;

std::string fmt(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

void require_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw PlanError(field, "must be a finite number");
}

}  // namespace

std::string_view to_string(Motion motion) noexcept {
  return kMotionNames[static_cast<std::size_t>(motion)];
}

std::optional<Motion> motion_from_string(std::string_view name) noexcept {
  const auto it = std::find(kMotionNames.begin(), kMotionNames.end(), name);
  if (it == kMotionNames.end()) return std::nullopt;
  return static_cast<Motion>(it - kMotionNames.begin());
}

std::optional<PlanSpec> preset(std::string_view name) {
  PlanSpec s;
  if (name == "paper") {
    s.profile = ProfileKind::blended;
    s.motion = Motion::plantarflexion_dorsiflexion;
    s.omega_max_rad_s = 0.09;
    s.ramp_s = 2.0;
    s.amplitude_rad = 0.45;  // θ = ω_m(T_e/2 − T_1) with T_e = 14 s: 25.783°
    return s;
  }
  const std::pair<std::string_view, std::pair<Motion, double>> table1[] = {
      {"table1-x", {Motion::plantarflexion_dorsiflexion, 0.5}},
      {"table1-y", {Motion::inversion_eversion, 0.35}},
      {"table1-z", {Motion::adduction_abduction, 0.56}}};
  for (const auto& [key, value] : table1) {
    if (name != key) continue;
    s.profile = ProfileKind::sine;
    s.motion = value.first;
    s.amplitude_rad = value.second;
    s.omega_max_rad_s = value.second / 3.0;  // θ·sin(t/3): peak speed θ/3
    return s;
  }
  return std::nullopt;
}

std::vector<std::string_view> preset_names() {
  return {"paper", "table1-x", "table1-y", "table1-z"};
}

Plan::Plan(const PlanSpec& spec) : spec_(spec) {
  require_finite("amplitude_deg", spec.amplitude_rad);
  require_finite("omega_max_deg_s", spec.omega_max_rad_s);
  require_finite("ramp_s", spec.ramp_s);
  require_finite("hold_s", spec.hold_s);
  require_finite("warmup_start_fraction", spec.warmup_start_fraction);
  if (!(spec.amplitude_rad > 0.0 && spec.amplitude_rad < kPi / 2))
    throw PlanError("amplitude_deg", "must be in (0, 90) deg");
  const double amplitude_neg = spec.amplitude_neg_rad.value_or(spec.amplitude_rad);
  require_finite("amplitude_neg_deg", amplitude_neg);
  if (!(amplitude_neg >= 0.0 && amplitude_neg < kPi / 2))
    throw PlanError("amplitude_neg_deg", "must be in [0, 90) deg (0: one-sided)");
  if (!(spec.omega_max_rad_s > 0.0)) throw PlanError("omega_max_deg_s", "must be positive");
  const bool uses_ramp = spec.profile != ProfileKind::sine;
  if (uses_ramp && !(spec.ramp_s > 0.0)) throw PlanError("ramp_s", "must be positive");
  if (!(spec.ramp_s >= 0.0)) throw PlanError("ramp_s", "must not be negative");
  if (spec.cycles < 1 || spec.cycles > kMaxCycles)
    throw PlanError("cycles", "must be in [1, " + std::to_string(kMaxCycles) + "]");
  if (!(spec.hold_s >= 0.0 && spec.hold_s <= kMaxHoldS))
    throw PlanError("hold_s", "must be in [0, " + fmt(kMaxHoldS) + "] s");
  if (spec.warmup_cycles < 0 || spec.warmup_cycles >= spec.cycles)
    throw PlanError("warmup_cycles", "must be in [0, cycles − 1]");
  if (!(spec.warmup_start_fraction > 0.0 && spec.warmup_start_fraction <= 1.0))
    throw PlanError("warmup_start_fraction", "must be in (0, 1]");

  double t = 0.0;
  for (int cycle = 0; cycle < spec.cycles; ++cycle) {
    const double f = cycle < spec.warmup_cycles
                         ? spec.warmup_start_fraction +
                               (1.0 - spec.warmup_start_fraction) * cycle / spec.warmup_cycles
                         : 1.0;
    for (const double sign : {1.0, -1.0}) {
      const double theta = f * (sign > 0 ? spec.amplitude_rad : amplitude_neg);
      if (theta <= 0.0) continue;  // one-sided plan
      Excursion e{spec.profile, theta, spec.omega_max_rad_s, uses_ramp ? spec.ramp_s : 0.0,
                  spec.hold_s};
      // Paper condition: 0 < T_1 ≤ T_e/4, i.e. a constant-speed phase of length ≥ 0.
      if (uses_ramp && spec.ramp_s > e.motion_duration_s() / 4 * (1 + 1e-12)) {
        throw PlanError("ramp_s",
                        "ramp longer than a quarter excursion (T_1 = " + fmt(spec.ramp_s) +
                            " s > T_e/4 = " + fmt(e.motion_duration_s() / 4) + " s for " +
                            fmt(rad_to_deg(theta)) + " deg" + (f < 1.0 ? " in warm-up" : "") + ")");
      }
      excursions_.push_back({t, sign, cycle, e});
      t += e.duration_s();
    }
  }
  duration_s_ = t;
  // Peaks for the loop's pause and resume ramps, sampled at 2000 points per excursion. Every
  // excursion shares ω_m and T_1; only the warm-up widens: the warm-up's and the last two
  // cover every shape without sampling a 10 000-cycle plan in full.
  const std::size_t distinct = 2 * static_cast<std::size_t>(std::max(0, spec.warmup_cycles) + 1);
  for (std::size_t i = 0; i < excursions_.size(); ++i) {
    if (i >= distinct && i + 2 < excursions_.size()) continue;
    const Excursion& e = excursions_[i].shape;
    for (int k = 0; k <= 2000; ++k) {
      const MotionState m = e.evaluate(e.duration_s() * k / 2000.0);
      peak_omega_rad_s_ = std::max(peak_omega_rad_s_, std::abs(m.omega));
      peak_accel_rad_s2_ = std::max(peak_accel_rad_s2_, std::abs(m.accel));
    }
  }
  if (spec.profile == ProfileKind::sine) {
    warnings_.push_back(
        "sine_not_at_rest: the sine profile starts and ends at peak speed (paper condition (1) "
        "fails); a session runs it only with a blended lead-in and lead-out");
  }
}

const PlannedExcursion& Plan::excursion_at(double t_s) const noexcept {
  // Last excursion starting at or before t.
  auto it = std::upper_bound(excursions_.begin(), excursions_.end(), t_s,
                             [](double v, const PlannedExcursion& e) { return v < e.t0_s; });
  if (it != excursions_.begin()) --it;
  return *it;
}

int Plan::cycle_at(double t_s) const noexcept {
  return excursion_at(std::clamp(t_s, 0.0, duration_s_)).cycle;
}

MotionState Plan::sample(double t_s) const noexcept {
  const double t = std::clamp(t_s, 0.0, duration_s_);
  const PlannedExcursion* it = &excursion_at(t);
  const MotionState m = it->shape.evaluate(t - it->t0_s);
  return {it->sign * m.angle, it->sign * m.omega, it->sign * m.accel, it->sign * m.jerk};
}

TrajectorySample sample_trajectory(const Plan& plan, const Kinematics& kinematics,
                                   double t_s) noexcept {
  TrajectorySample s;
  s.motion = plan.sample(t_s);
  s.pose = plan.pose(s.motion.angle);
  s.ik = kinematics.inverse(s.pose);
  return s;
}

}  // namespace ankle::core
