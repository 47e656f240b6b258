#include "ankle/core/assessment.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "ankle/core/limits.hpp"

namespace ankle::core {
namespace {

constexpr double kMinRangeRad = deg_to_rad(1.0);

std::string deg_text(double rad) {
  std::ostringstream s;
  s.precision(3);
  s << rad_to_deg(rad) << "°";
  return s.str();
}

/// The ROM direction (plantarflexion, dorsiflexion, ...) of `sign` on `axis`.
std::string_view direction_name(int axis, int sign) {
  return to_string(rom_direction(axis, sign));
}

/// A Transfer's brake from speed `omega` at acceleration `accel`: its duration and distance.
double brake_distance_rad(double omega, double accel) {
  const double brake_s = omega > 0.0 ? std::max(0.05, kPi * omega / (2.0 * accel)) : 0.0;
  return omega * brake_s / 2.0;
}

}  // namespace

std::string_view to_string(AssessmentDirections d) noexcept {
  switch (d) {
    case AssessmentDirections::both:
      return "both";
    case AssessmentDirections::positive:
      return "positive";
    case AssessmentDirections::negative:
      return "negative";
  }
  return "both";
}

std::optional<AssessmentDirections> assessment_directions_from_string(
    std::string_view name) noexcept {
  for (const auto d :
       {AssessmentDirections::both, AssessmentDirections::positive, AssessmentDirections::negative})
    if (to_string(d) == name) return d;
  return std::nullopt;
}

DirectionOrder direction_order(AssessmentDirections d) noexcept {
  switch (d) {
    case AssessmentDirections::positive:
      return {{1, 1}, 1};
    case AssessmentDirections::negative:
      return {{-1, -1}, 1};
    case AssessmentDirections::both:
      break;
  }
  return {{1, -1}, 2};
}

std::string_view to_string(AssessmentStop s) noexcept {
  return s == AssessmentStop::torque_threshold ? "torque_threshold" : "range_end";
}

std::string_view to_string(AssessmentPhase p) noexcept {
  switch (p) {
    case AssessmentPhase::rest:
      return "rest";
    case AssessmentPhase::outward:
      return "outward";
    case AssessmentPhase::returning:
      return "returning";
    case AssessmentPhase::done:
      return "done";
  }
  return "done";
}

Assessment::Assessment(const AssessmentSpec& spec, const RomLimits& device_rom, double margin_rad)
    : spec_(spec) {
  const double v = spec.speed_rad_s;
  if (!(v >= kMinAssessmentSpeedRadS && v <= kMaxAssessmentSpeedRadS + 1e-12))
    throw PlanError("speed_deg_s", "the assessment's speed must lie between " +
                                       deg_text(kMinAssessmentSpeedRadS) + "/s and " +
                                       deg_text(kMaxAssessmentSpeedRadS) + "/s");
  const double t = spec.torque_threshold_nm;
  if (!(t >= kMinAssessmentTorqueNm && t <= kMaxAssessmentTorqueNm)) {
    std::ostringstream s;
    s << "the resistance threshold must lie between " << kMinAssessmentTorqueNm << " and "
      << kMaxAssessmentTorqueNm << " N·m";
    throw PlanError("torque_threshold_nm", s.str());
  }
  const int ax = axis();
  for (const int sign : {1, -1}) {
    const double device =
        (sign > 0 ? device_rom.positive_rad(ax) : device_rom.negative_rad(ax)) - margin_rad;
    const std::optional<double>& cap = sign > 0 ? spec.max_positive_rad : spec.max_negative_rad;
    double end = device;
    if (cap) {
      if (!(*cap >= kMinRangeRad && *cap <= device + 1e-9))
        throw PlanError(sign > 0 ? "max_positive_deg" : "max_negative_deg",
                        "the furthest " + std::string(direction_name(ax, sign)) +
                            " must lie between " + deg_text(kMinRangeRad) + " and " +
                            deg_text(device) + " on this device");
      end = std::min(*cap, device);
    }
    range_end_rad_[sign > 0 ? 0 : 1] = end;
  }
  const DirectionOrder order = direction_order(spec.directions);
  signs_ = order.signs;
  direction_count_ = order.count;
}

double Assessment::max_duration_s() const noexcept {
  const double v = spec_.speed_rad_s;
  double total = 0.0;
  for (int i = 0; i < direction_count_; ++i) {
    const double range = range_end_rad(signs_[i]);
    // Rest, out (with the start's ramp), brake, and back at the Transfer's pace (1.875·h/v).
    total += kAssessmentTareS + range / v + v / kAssessmentAccelRadS2 + 1.0 + 1.875 * range / v;
  }
  return total;
}

AssessmentMotion::AssessmentMotion(const Assessment& assessment) noexcept
    : assessment_(&assessment) {
  begin_direction(0);
}

void AssessmentMotion::begin_direction(int index) noexcept {
  index_ = index;
  sign_ = assessment_->direction_sign(index);
  phase_ = AssessmentPhase::rest;
  phase_t_s_ = 0.0;
  tare_sum_nm_ = 0.0;
  tare_count_ = 0;
  tare_nm_ = 0.0;
  resistance_nm_ = 0.0;
  over_count_ = 0;
  state_ = {};
  peak_rad_ = 0.0;
  pending_ = {};
}

void AssessmentMotion::begin_return(double brake_accel_rad_s2) noexcept {
  const int axis = assessment_->axis();
  TransferState start;
  start.pose[axis] = state_.angle;
  start.rate_rad_s[axis] = state_.omega;
  TransferLimits limits;
  limits.rate_rad_s = assessment_->spec().speed_rad_s;
  limits.accel_rad_s2 = brake_accel_rad_s2;  // the way back stays within v (1.875·h/v)
  back_ = Transfer::plan(start, Pose::Zero(), limits);
  phase_ = AssessmentPhase::returning;
  phase_t_s_ = 0.0;
}

AssessmentMotion::Output AssessmentMotion::step(const Input& in) noexcept {
  Output out;
  if (assessment_ == nullptr || phase_ == AssessmentPhase::done) return out;
  const AssessmentSpec& spec = assessment_->spec();
  const double s = static_cast<double>(sign_);
  if (phase_ != AssessmentPhase::rest) resistance_nm_ = s * (in.torque_nm - tare_nm_);
  switch (phase_) {
    case AssessmentPhase::rest:
      tare_sum_nm_ += in.torque_nm;
      ++tare_count_;
      phase_t_s_ += in.dtau_s;
      if (phase_t_s_ >= kAssessmentTareS) {
        tare_nm_ = tare_sum_nm_ / tare_count_;
        phase_ = AssessmentPhase::outward;
        phase_t_s_ = 0.0;
      }
      break;
    case AssessmentPhase::outward: {
      peak_rad_ = std::max(peak_rad_, s * in.measured_angle_rad);
      phase_t_s_ += in.dtau_s;
      // Speed ramps up along a cosine to v within the acceleration, then stays at v.
      const double v = spec.speed_rad_s;
      const double ramp_s = kPi * v / (2.0 * kAssessmentAccelRadS2);
      const double t = phase_t_s_;
      double distance = 0.0, omega = v, accel = 0.0;
      if (t < ramp_s) {
        const double w = kPi / ramp_s;
        distance = v / 2.0 * (t - std::sin(w * t) / w);
        omega = v / 2.0 * (1.0 - std::cos(w * t));
        accel = v / 2.0 * w * std::sin(w * t);
      } else {
        distance = v * ramp_s / 2.0 + v * (t - ramp_s);
      }
      state_ = {s * distance, s * omega, s * accel, 0.0};
      over_count_ = resistance_nm_ >= spec.torque_threshold_nm ? over_count_ + 1 : 0;
      const double end = assessment_->range_end_rad(sign_);
      if (over_count_ >= kAssessmentConfirmCycles) {
        pending_ = {sign_, std::max(0.0, s * in.measured_angle_rad), resistance_nm_,
                    AssessmentStop::torque_threshold};
        begin_return(kAssessmentStopAccelRadS2);
      } else if (distance + omega * in.dtau_s + brake_distance_rad(omega, kAssessmentAccelRadS2) >=
                 end) {
        // Braking from the next step would carry it past the end: brake now, and stop short
        // of the end by less than one step.
        pending_ = {sign_, 0.0, 0.0, AssessmentStop::range_end};
        begin_return(kAssessmentAccelRadS2);
      }
      out.setpoint = state_;
      return out;
    }
    case AssessmentPhase::returning: {
      phase_t_s_ += in.dtau_s;
      const int axis = assessment_->axis();
      const TransferState ts = back_.sample(phase_t_s_);
      state_ = {ts.pose[axis], ts.rate_rad_s[axis], ts.accel_rad_s2[axis], 0.0};
      if (pending_.sign != 0) {
        // Reported once the brake has brought the motion to rest at its far end.
        peak_rad_ = std::max(peak_rad_, s * in.measured_angle_rad);
        if (s * state_.omega <= 0.0) {
          if (pending_.stop == AssessmentStop::range_end) {
            pending_.reached_rad = peak_rad_;
            pending_.resistance_nm = resistance_nm_;
          }
          out.direction_ended = true;
          out.result = pending_;
          pending_.sign = 0;
        }
      }
      if (phase_t_s_ >= back_.duration_s()) {
        state_ = {};
        if (index_ + 1 < assessment_->direction_count())
          begin_direction(index_ + 1);
        else
          phase_ = AssessmentPhase::done;
      }
      out.setpoint = state_;
      return out;
    }
    case AssessmentPhase::done:
      break;
  }
  out.setpoint = state_;
  return out;
}

}  // namespace ankle::core
