// Active programs' names and validation (active_program.hpp).
#include "ankle/core/active_program.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "ankle/core/bound_words.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/low_pass.hpp"

namespace ankle::core {
namespace {

constexpr std::array<std::string_view, 5> kKindNames{"isometric", "isokinetic", "isotonic",
                                                     "assist_as_needed", "active_rom"};
constexpr std::array<std::string_view, 2> kContractionNames{"concentric", "eccentric"};
constexpr std::array<std::string_view, 3> kSideNames{"unknown", "left", "right"};

template <typename Enum, std::size_t N>
std::optional<Enum> from_name(const std::array<std::string_view, N>& names,
                              std::string_view name) noexcept {
  for (std::size_t i = 0; i < N; ++i)
    if (names[i] == name) return static_cast<Enum>(i);
  return std::nullopt;
}

std::string degrees_words(double angle_rad) {
  std::ostringstream s;
  s << rad_to_deg(angle_rad);
  return s.str();
}

void require(bool ok, const char* field, const std::string& what) {
  if (!ok) throw PlanError(field, what);
}

// A stroke's furthest angle in one direction: within the patient's range less the margin.
void require_furthest(double angle_rad, double end_rad, const char* field,
                      const std::string& direction) {
  require(angle_rad >= 0.0 && angle_rad <= end_rad + 1e-9, field,
          "the furthest " + direction + " " + between_words(0.0, end_rad, "°", 180.0 / kPi) +
              " (the patient's range less the margin)");
}

/// A point-to-point transfer's duration at TransferLimits' defaults, generously (min-jerk:
/// 1.875·h/v or √(5.77·h/a), whichever is longer, plus its brake and rounding).
double transfer_bound_s(double distance_rad) {
  const TransferLimits l;
  return std::max(1.875 * distance_rad / l.rate_rad_s,
                  std::sqrt(5.78 * distance_rad / l.accel_rad_s2)) +
         0.5;
}

}  // namespace

std::string_view to_string(ActiveKind k) noexcept {
  return kKindNames[static_cast<std::size_t>(k)];
}
std::optional<ActiveKind> active_kind_from_string(std::string_view name) noexcept {
  return from_name<ActiveKind>(kKindNames, name);
}
std::string_view to_string(Contraction c) noexcept {
  return kContractionNames[static_cast<std::size_t>(c)];
}
std::optional<Contraction> contraction_from_string(std::string_view name) noexcept {
  return from_name<Contraction>(kContractionNames, name);
}
std::string_view to_string(Side s) noexcept {
  return kSideNames[static_cast<std::size_t>(s)];
}
std::optional<Side> side_from_string(std::string_view name) noexcept {
  return from_name<Side>(kSideNames, name);
}

ActiveProgram::ActiveProgram(const ActiveSpec& spec, const RomLimits& rom, double margin_rad,
                             double sample_hz, const PassiveTorqueCurve& passive)
    : spec_(spec), sample_hz_(sample_hz) {
  const int ax = axis();
  const double pos_end = rom.positive_rad(ax) - margin_rad;
  const double neg_end = rom.negative_rad(ax) - margin_rad;
  const std::string pos_name(to_string(rom_direction(ax, 1)));
  const std::string neg_name(to_string(rom_direction(ax, -1)));
  require(spec.torque_limit_nm >= kMinActiveTorqueNm && spec.torque_limit_nm <= kMaxActiveTorqueNm,
          "torque_limit_nm", between_words(kMinActiveTorqueNm, kMaxActiveTorqueNm, " N·m"));
  try {
    (void)LowPass2(spec.torque.cutoff_hz, sample_hz);
  } catch (const std::invalid_argument&) {
    throw PlanError("torque_cutoff_hz",
                    between_words(kMinCutoffShare * sample_hz, kMaxCutoffShare * sample_hz,
                                  " Hz at this loop rate"));
  }
  require(spec.spasm_rate_nm_s >= kMinSpasmRateNmS && spec.spasm_rate_nm_s <= kMaxSpasmRateNmS,
          "spasm_rate_nm_s", between_words(kMinSpasmRateNmS, kMaxSpasmRateNmS, " N·m/s"));
  require(spec.torque.tare_s >= 0.1 && spec.torque.tare_s <= 5.0, "tare_s",
          between_words(0.1, 5.0, " s"));
  if (!passive.empty() && passive.axis() != ax)
    throw PlanError("passive", "the passive curve is of another axis than the program's");
  estimator_ = PatientTorqueEstimator(spec.torque, sample_hz, passive);
  passive_positive_rad_ = rom.positive_rad(ax);
  passive_negative_rad_ = rom.negative_rad(ax);
  if (is_admittance(spec.kind)) {
    validate_admittance(rom, margin_rad);
    return;
  }
  if (spec.kind == ActiveKind::isometric) {
    const IsometricSpec& s = spec.isometric;
    require(s.then_angle_count >= 0 && s.then_angle_count < kMaxIsometricAngles, "angles_deg",
            "at most " + std::to_string(kMaxIsometricAngles) + " angles");
    std::string out_of_range =
        "the angle held must lie within the patient's range less the margin: ";
    out_of_range += between_words(-neg_end, pos_end, "°", 180.0 / kPi);
    out_of_range += " (" + neg_name + " to " + pos_name + ")";
    for (int k = 0; k < s.angle_count(); ++k)
      require(s.angle(k) <= pos_end + 1e-9 && -s.angle(k) <= neg_end + 1e-9,
              s.then_angle_count == 0 ? "angle_deg" : "angles_deg", out_of_range);
    require(s.contractions_per_direction >= 1 && s.contractions_per_direction <= 10,
            "contractions_per_direction", between_words(1, 10, ""));
    require(s.contraction_s >= 1.0 && s.contraction_s <= 15.0, "contraction_s",
            between_words(1, 15, " s"));
    require(s.rest_s >= 1.0 && s.rest_s <= 120.0, "rest_s", between_words(1, 120, " s"));
    const DirectionOrder order = direction_order(s.directions);
    signs_ = order.signs;
    direction_count_ = order.count;
    return;
  }
  const IsokineticSpec& s = spec.isokinetic;
  require(
      s.speed_rad_s >= kMinIsokineticSpeedRadS && s.speed_rad_s <= kMaxIsokineticSpeedRadS + 1e-12,
      "speed_deg_s",
      between_words(kMinIsokineticSpeedRadS, kMaxIsokineticSpeedRadS, " °/s", 180.0 / kPi));
  require_furthest(s.positive_rad, pos_end, "positive_deg", pos_name);
  require_furthest(s.negative_rad, neg_end, "negative_deg", neg_name);
  const double ramps = s.speed_rad_s * ramp_s();  // both ramps of a stroke together
  if (!(s.positive_rad + s.negative_rad >= ramps + kMinConstantSpeedRangeRad)) {
    std::ostringstream m;
    m.precision(3);
    m << "the range (" << rad_to_deg(s.positive_rad + s.negative_rad) << "°) is too short for "
      << rad_to_deg(s.speed_rad_s) << " °/s: its ramps need " << rad_to_deg(ramps)
      << "° and at least " << rad_to_deg(kMinConstantSpeedRangeRad)
      << "° must be at the set speed; widen the range or lower the speed";
    throw PlanError("speed_deg_s", m.str());
  }
  require(s.repetitions >= 1 && s.repetitions <= 20, "repetitions", between_words(1, 20, ""));
  require(s.rest_s >= 0.0 && s.rest_s <= 60.0, "rest_s", between_words(0, 60, " s"));
}

void ActiveProgram::validate_admittance(const RomLimits& rom, double margin_rad) {
  const int ax = axis();
  const double pos_end = rom.positive_rad(ax) - margin_rad;
  const double neg_end = rom.negative_rad(ax) - margin_rad;
  const std::string pos_name(to_string(rom_direction(ax, 1)));
  const std::string neg_name(to_string(rom_direction(ax, -1)));
  limits_ = core::admittance_limits(sample_hz_, spec_.torque.cutoff_hz);
  AdmittanceParameters& a = admittance_;
  a.wall_positive_rad = pos_end;
  a.wall_negative_rad = -neg_end;
  VirtualDynamics dynamics;
  if (spec_.kind == ActiveKind::isotonic) {
    const IsotonicSpec& s = spec_.isotonic;
    dynamics = s.dynamics;
    require_furthest(s.positive_rad, pos_end, "positive_deg", pos_name);
    require_furthest(s.negative_rad, neg_end, "negative_deg", neg_name);
    require(s.positive_rad + s.negative_rad >= 2.0 * kMinStrokeRad, "positive_deg",
            "the range must be at least " + degrees_words(2 * kMinStrokeRad) +
                "° wide (a stroke counts from " + degrees_words(kMinStrokeRad) + "°)");
    require(s.repetitions >= 1 && s.repetitions <= 50, "repetitions", between_words(1, 50, ""));
    require(s.duration_s >= 5.0 && s.duration_s <= 600.0, "duration_s",
            between_words(5, 600, " s"));
    a.wall_positive_rad = s.positive_rad;
    a.wall_negative_rad = -s.negative_rad;
    a.resist_nm = s.resist_nm;
  } else if (spec_.kind == ActiveKind::assist_as_needed) {
    const AssistSpec& s = spec_.assist;
    dynamics = s.dynamics;
    if (s.plan.motion != spec_.motion)
      throw PlanError("motion", "assist-as-needed follows its plan's motion: give the same one");
    plan_.emplace(s.plan);  // throws PlanError naming the plan's field
    require(plan_->peak_omega_rad_s() <= kAdmittanceSpeedRadS + 1e-9, "omega_max_rad_s",
            "the plan must stay within the admittance's 25 °/s");
    require(plan_->peak_accel_rad_s2() <= kAdmittanceAccelRadS2 + 1e-9, "ramp_s",
            "the plan must stay within the admittance's 45 °/s² (lengthen the ramp)");
    double lo = 0.0, hi = 0.0;
    for (double t = 0.0; t <= plan_->duration_s(); t += 0.01) {
      const double q = plan_->sample(t).angle;
      lo = std::min(lo, q);
      hi = std::max(hi, q);
    }
    require(hi <= pos_end + 1e-9 && -lo <= neg_end + 1e-9, "amplitude_rad",
            "the plan must lie within the patient's range less the margin: " +
                between_words(-neg_end, pos_end, "°", 180.0 / kPi) + " (" + neg_name + " to " +
                pos_name + ")");
    // The walls a little beyond the plan (the patient may lead it), inside their range.
    a.wall_positive_rad = std::min(pos_end, hi + deg_to_rad(2.0));
    a.wall_negative_rad = -std::min(neg_end, -lo + deg_to_rad(2.0));
    require(s.min_stiffness_nm_rad >= 0.0 && s.min_stiffness_nm_rad <= s.max_stiffness_nm_rad,
            "min_stiffness_nm_rad", "must lie between 0 and max_stiffness_nm_rad");
    const double k_max = limits_.max_stiffness_nm_rad(dynamics.inertia_kg_m2);
    require(s.max_stiffness_nm_rad > 0.0 && s.max_stiffness_nm_rad <= k_max, "max_stiffness_nm_rad",
            between_words(0.0, k_max,
                          " N·m/rad at this inertia and loop rate (the virtual spring's "
                          "mode must stay below a tenth of the loop rate)"));
    require(s.adapt_per_s >= 0.05 && s.adapt_per_s <= 10.0, "adapt_per_s",
            between_words(0.05, 10, " per second"));
    require(s.behind_rad >= deg_to_rad(0.1) && s.behind_rad <= deg_to_rad(5.0), "behind_deg",
            between_words(0.1, 5, "°"));
    a.stiffness_nm_rad = s.max_stiffness_nm_rad;
  } else {
    const ActiveRomSpec& s = spec_.rom;
    dynamics = s.dynamics;
    // A degree inside the limits less the margin: pushed against its wall the foot overshoots
    // it by the servo's give (0.5° at 6 N·m tripped rom_exceeded at the patient's limit).
    a.wall_positive_rad = std::max(0.0, pos_end - deg_to_rad(1.0));
    a.wall_negative_rad = -std::max(0.0, neg_end - deg_to_rad(1.0));
    require(s.attempt_s >= 2.0 && s.attempt_s <= 30.0, "attempt_s", between_words(2, 30, " s"));
    const DirectionOrder order = direction_order(s.directions);
    signs_ = order.signs;
    direction_count_ = order.count;
  }
  a.inertia_kg_m2 = dynamics.inertia_kg_m2;
  a.damping_nm_s_rad = dynamics.damping_nm_s_rad;
  check_admittance(a, limits_);
}

double ActiveProgram::ramp_s() const noexcept {
  // A cosine ramp to v peaks at π·v/(2·t_r) in acceleration.
  return kPi * spec_.isokinetic.speed_rad_s / (2.0 * kIsokineticAccelRadS2);
}

double ActiveProgram::speed_limit_rad_s() const noexcept {
  const TransferLimits transfer;
  if (is_admittance(spec_.kind))
    return std::max(admittance_.speed_limit_rad_s, transfer.rate_rad_s);
  return spec_.kind == ActiveKind::isokinetic
             ? std::max(spec_.isokinetic.speed_rad_s, transfer.rate_rad_s)
             : transfer.rate_rad_s;
}

double ActiveProgram::max_duration_s() const noexcept {
  // The zero may be retaken up to its attempts before the program goes on.
  const double tare = spec_.torque.tare_s * spec_.torque.tare_attempts;
  const double back =
      transfer_bound_s(std::max(admittance_.wall_positive_rad, -admittance_.wall_negative_rad));
  switch (spec_.kind) {
    case ActiveKind::isotonic:
      return tare + spec_.isotonic.duration_s + back;
    case ActiveKind::assist_as_needed:
      return tare + 1.1 * plan_->duration_s() + back;
    case ActiveKind::active_rom:
      return tare + direction_count_ * spec_.rom.attempt_s + back;
    default:
      break;
  }
  if (spec_.kind == ActiveKind::isometric) {
    const IsometricSpec& s = spec_.isometric;
    // To the first angle, from each to the next, back to neutral; a zero and every contraction
    // at each.
    double moving = transfer_bound_s(std::abs(s.angle(0))) +
                    transfer_bound_s(std::abs(s.angle(s.angle_count() - 1)));
    for (int k = 1; k < s.angle_count(); ++k)
      moving += transfer_bound_s(std::abs(s.angle(k) - s.angle(k - 1)));
    return moving + s.angle_count() * (tare + direction_count_ * s.contractions_per_direction *
                                                  (s.contraction_s + s.rest_s));
  }
  const IsokineticSpec& s = spec_.isokinetic;
  const double stroke = (s.positive_rad + s.negative_rad) / s.speed_rad_s + ramp_s();
  return tare + transfer_bound_s(s.negative_rad) + s.repetitions * (s.rest_s + 2.0 * stroke) +
         transfer_bound_s(s.negative_rad);
}

}  // namespace ankle::core
