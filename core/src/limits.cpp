#include "ankle/core/limits.hpp"

#include <algorithm>

namespace ankle::core {
namespace {

constexpr std::array<std::string_view, kLimitCount> kNames = {
    "plantarflexion", "dorsiflexion",  "inversion",           "eversion",
    "adduction",      "abduction",     "stroke_leg1",         "stroke_leg2",
    "stroke_leg3",    "angular_speed", "angular_acceleration"};

}  // namespace

std::string_view to_string(Limit limit) noexcept {
  return kNames[static_cast<std::size_t>(limit)];
}

std::optional<Limit> limit_from_string(std::string_view name) noexcept {
  const auto it = std::find(kNames.begin(), kNames.end(), name);
  if (it == kNames.end()) return std::nullopt;
  return static_cast<Limit>(it - kNames.begin());
}

LimitUnit unit_of(Limit limit) noexcept {
  switch (limit) {
    case Limit::stroke_leg1:
    case Limit::stroke_leg2:
    case Limit::stroke_leg3:
      return LimitUnit::length_m;
    case Limit::angular_speed:
      return LimitUnit::speed_rad_s;
    case Limit::angular_acceleration:
      return LimitUnit::accel_rad_s2;
    default:
      return LimitUnit::angle_rad;
  }
}

bool Violations::contains(Limit limit) const noexcept {
  return std::any_of(begin(), end(), [limit](const Violation& v) { return v.limit == limit; });
}

Violations check_pose(const RomLimits& rom, const StrokeLimits& stroke, const Vec3& pose_rad,
                      const Vec3& displacement_m) noexcept {
  Violations out;
  for (int axis = 0; axis < 3; ++axis) {
    const double angle = pose_rad[axis];
    // Written so that NaN fails closed: it is reported as a violation, never as reachable.
    if (!(angle <= rom.positive_rad(axis))) {
      out.add(rom_direction(axis, 1), angle, rom.positive_rad(axis));
    } else if (-angle > rom.negative_rad(axis)) {
      out.add(rom_direction(axis, -1), -angle, rom.negative_rad(axis));
    }
  }
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double d = displacement_m[leg];
    const auto limit = static_cast<Limit>(static_cast<int>(Limit::stroke_leg1) + leg);
    if (!(d <= stroke.max_m)) {
      out.add(limit, d, stroke.max_m);
    } else if (d < stroke.min_m) {
      out.add(limit, -d, -stroke.min_m);
    }
  }
  return out;
}

}  // namespace ankle::core
