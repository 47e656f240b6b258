// The simulated patient's scripted effort (patient_effort.hpp).
#include "ankle/sim/patient_effort.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace ankle::sim {
namespace {

constexpr std::array<std::string_view, 6> kEffortNames = {"none",     "constant",     "ramp",
                                                          "sinusoid", "contractions", "bursts"};

/// A smooth 0→1 over `rise_s` (half a cosine), so an effort has no step the filter rings on.
double smooth_rise(double t, double rise_s) noexcept {
  if (t <= 0.0) return 0.0;
  if (t >= rise_s) return 1.0;
  return 0.5 * (1.0 - std::cos(std::numbers::pi * t / rise_s));
}

/// One contraction's shape: rise, hold, fall over `on_s`.
double pulse(double t, double on_s, double rise_s) noexcept {
  if (t < 0.0 || t > on_s) return 0.0;
  const double r = std::min(rise_s, on_s / 2.0);
  return std::min(smooth_rise(t, r), smooth_rise(on_s - t, r));
}

/// A reproducible number in [0, 1) from the seed and an index (splitmix64).
double hash_unit(std::uint64_t seed, std::uint64_t index) noexcept {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

void require(bool ok, const char* field, const std::string& what) {
  if (!ok) throw std::invalid_argument(std::string(field) + ": " + what);
}

}  // namespace

std::string_view to_string(EffortKind k) noexcept {
  return kEffortNames[static_cast<std::size_t>(k)];
}

std::optional<EffortKind> effort_kind_from_string(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kEffortNames.size(); ++i)
    if (kEffortNames[i] == name) return static_cast<EffortKind>(i);
  return std::nullopt;
}

void EffortScript::validate() const {
  std::ostringstream max;
  max << "must lie between -" << kMaxScriptedEffortNm << " and " << kMaxScriptedEffortNm << " N·m";
  require(std::abs(torque_nm) <= kMaxScriptedEffortNm, "torque_nm", max.str());
  require(start_s >= 0.0, "start_s", "must not be negative");
  require(rise_s >= 0.01 && rise_s <= 60.0, "rise_s", "must lie between 0.01 and 60 s");
  require(fatigue_per_s >= 0.0 && fatigue_per_s <= 1.0, "fatigue_per_s",
          "must lie between 0 and 1 per second");
  require(frequency_hz > 0.0 && frequency_hz <= 5.0, "frequency_hz",
          "must lie above 0 and at most 5 Hz");
  require(on_s >= 0.05 && on_s <= 60.0, "on_s", "must lie between 0.05 and 60 s");
  require(off_s >= 0.0 && off_s <= 60.0, "off_s", "must lie between 0 and 60 s");
  require(per_direction >= 0, "per_direction", "must not be negative");
  require(bursts_per_s > 0.0 && bursts_per_s <= 10.0, "bursts_per_s",
          "must lie above 0 and at most 10 per second");
}

PatientEffort::PatientEffort(const std::array<EffortScript, 3>& scripts, double rest_s)
    : scripts_(scripts), rest_s_(rest_s) {
  for (const EffortScript& s : scripts_)
    s.validate();
  require(rest_s >= 0.0 && rest_s <= 60.0, "rest_s", "must lie between 0 and 60 s");
}

bool PatientEffort::any() const noexcept {
  return std::any_of(scripts_.begin(), scripts_.end(), [](const EffortScript& s) {
    return s.kind != EffortKind::none && s.torque_nm != 0.0;
  });
}

std::array<double, 3> PatientEffort::torque_nm(double t_s) const noexcept {
  double t = t_s - origin_s_ - rest_s_;
  double share = 1.0;
  if (t < 0.0) {
    // Letting go of the script under way before the start, then relaxed.
    const double since_start = t_s - origin_s_;
    share = since_start < 0.0 ? 1.0 : 1.0 - smooth_rise(since_start, kLetGoS);
    t = t_s - previous_origin_s_ - rest_s_;
    if (!letting_go_ || share <= 0.0 || t < 0.0) return {0.0, 0.0, 0.0};
  }
  return {share * axis_torque_nm(scripts_[0], t), share * axis_torque_nm(scripts_[1], t),
          share * axis_torque_nm(scripts_[2], t)};
}

double PatientEffort::axis_torque_nm(const EffortScript& s, double t_s) noexcept {
  const double t = t_s - s.start_s;
  if (t < 0.0) return 0.0;
  switch (s.kind) {
    case EffortKind::none:
      return 0.0;
    case EffortKind::constant:
      return s.torque_nm;
    case EffortKind::ramp: {
      const double tired = std::max(0.2, 1.0 - s.fatigue_per_s * std::max(0.0, t - s.rise_s));
      return s.torque_nm * smooth_rise(t, s.rise_s) * tired;
    }
    case EffortKind::sinusoid:
      return s.torque_nm * std::sin(2.0 * std::numbers::pi * s.frequency_hz * t);
    case EffortKind::contractions: {
      const double period = s.on_s + s.off_s;
      const auto index = static_cast<long>(std::floor(t / period));
      const double sign = s.per_direction > 0 && (index / s.per_direction) % 2 == 1 ? -1.0 : 1.0;
      return sign * s.torque_nm * pulse(t - static_cast<double>(index) * period, s.on_s, s.rise_s);
    }
    case EffortKind::bursts: {
      // Time in slots of one burst's length; each slot starts a burst with the probability
      // that gives bursts_per_s on average. The burst started in this slot or the last one
      // may still be on.
      const double slot_s = s.on_s;
      const auto slot = static_cast<std::uint64_t>(t / slot_s);
      double sum = 0.0;
      for (std::uint64_t k = slot > 0 ? slot - 1 : 0; k <= slot; ++k) {
        if (hash_unit(s.seed, 3 * k) >= std::min(1.0, s.bursts_per_s * slot_s)) continue;
        const double height = 0.5 + 0.5 * hash_unit(s.seed, 3 * k + 1);
        const double sign = hash_unit(s.seed, 3 * k + 2) < 0.5 ? -1.0 : 1.0;
        sum += sign * height * s.torque_nm *
               pulse(t - static_cast<double>(k) * slot_s, slot_s, std::min(s.rise_s, slot_s / 2));
      }
      return sum;
    }
  }
  return 0.0;
}

}  // namespace ankle::sim
