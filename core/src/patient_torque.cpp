// The patient's torque estimate and the relaxed ankle's curve (patient_torque.hpp).
#include "ankle/core/patient_torque.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ankle::core {

namespace {

/// The curve, at most kMaxPoints of it: evenly spaced samples of the original where longer.
void take_points(std::span<const PassivePoint> in,
                 std::array<PassivePoint, PassiveTorqueCurve::kMaxPoints>& out, std::size_t& count,
                 const char* name) {
  for (std::size_t i = 1; i < in.size(); ++i)
    if (!(in[i].angle_rad > in[i - 1].angle_rad))
      throw std::invalid_argument(std::string(name) + ": the passive curve's angles must increase");
  const std::size_t n = std::min(in.size(), out.size());
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = n < 2 ? 0 : k * (in.size() - 1) / (n - 1);
    out[k] = in[i];
  }
  count = n;
}

}  // namespace

PassiveTorqueCurve::PassiveTorqueCurve(int axis, std::span<const PassivePoint> positive,
                                       std::span<const PassivePoint> negative)
    : axis_(axis) {
  if (axis < 0 || axis > 2)
    throw std::invalid_argument("axis: the passive curve's axis must be 0, 1 or 2");
  take_points(positive, points_[0], counts_[0], "positive");
  take_points(negative, points_[1], counts_[1], "negative");
}

double PassiveTorqueCurve::resistance_nm(int direction, double magnitude_rad) const noexcept {
  const auto d = static_cast<std::size_t>(direction);
  const std::size_t n = counts_[d];
  if (n == 0) return 0.0;
  const auto& p = points_[d];
  if (magnitude_rad <= p[0].angle_rad)  // from zero at neutral to the first point
    return p[0].angle_rad > 0.0 ? p[0].resistance_nm * magnitude_rad / p[0].angle_rad : 0.0;
  if (magnitude_rad >= p[n - 1].angle_rad) return p[n - 1].resistance_nm;
  const auto* hi =
      std::upper_bound(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n), magnitude_rad,
                       [](double a, const PassivePoint& q) { return a < q.angle_rad; });
  const auto* lo = hi - 1;
  const double u = (magnitude_rad - lo->angle_rad) / (hi->angle_rad - lo->angle_rad);
  return lo->resistance_nm + u * (hi->resistance_nm - lo->resistance_nm);
}

Vec3 PassiveTorqueCurve::held_nm(const Vec3& pose) const noexcept {
  Vec3 held = Vec3::Zero();
  const double q = pose[axis_];
  // The resistance is against the motion away from neutral: the legs hold it in q's direction.
  held[axis_] = q >= 0.0 ? resistance_nm(0, q) : -resistance_nm(1, -q);
  return held;
}

PatientTorqueEstimator::PatientTorqueEstimator(const TorqueEstimateSettings& settings,
                                               double sample_hz, const PassiveTorqueCurve& passive)
    : settings_(settings), passive_(passive) {
  for (LowPass2& f : filters_)
    f = LowPass2(settings.cutoff_hz, sample_hz);
  if (!(settings.tare_s * sample_hz >= 1.0))
    throw std::invalid_argument("tare_s: the torque's offset needs at least one cycle at rest");
  if (!(settings.rest_spread_nm > 0.0))
    throw std::invalid_argument("rest_spread_nm: the rest bound on the torque must be above 0");
  if (!(settings.rest_motion_rad > 0.0))
    throw std::invalid_argument("rest_motion_rad: the rest bound on the motion must be above 0");
  if (settings.tare_attempts < 1)
    throw std::invalid_argument("tare_attempts: the zero needs at least one attempt");
  tare_samples_ = static_cast<int>(std::lround(settings.tare_s * sample_hz));
  restart();
}

void PatientTorqueEstimator::begin_window() noexcept {
  ++attempt_;
  tare_count_ = 0;
  tare_sum_nm_.setZero();
  tare_min_nm_.setConstant(std::numeric_limits<double>::infinity());
  tare_max_nm_.setConstant(-std::numeric_limits<double>::infinity());
  pose_min_.setConstant(std::numeric_limits<double>::infinity());
  pose_max_.setConstant(-std::numeric_limits<double>::infinity());
}

bool PatientTorqueEstimator::window_at_rest() const noexcept {
  return (tare_max_nm_ - tare_min_nm_).maxCoeff() <= settings_.rest_spread_nm &&
         (pose_max_ - pose_min_).maxCoeff() <= settings_.rest_motion_rad;
}

void PatientTorqueEstimator::restart() noexcept {
  attempt_ = 0;
  tared_ = failed_ = false;
  begin_window();
  offset_nm_.setZero();
  raw_nm_.setZero();
  filtered_nm_.setZero();
  for (LowPass2& f : filters_)
    f.reset(0.0);
}

const Vec3& PatientTorqueEstimator::step(const Vec3& measured_pose,
                                         const Vec3& held_torque_nm) noexcept {
  if (failed_) return filtered_nm_;
  if (!tared_) {
    // The relaxed ankle's share is taken out of the offset too, so that a session starting
    // away from neutral does not count its resistance twice.
    const Vec3 rest_nm = held_torque_nm - passive_.held_nm(measured_pose);
    tare_sum_nm_ += rest_nm;
    tare_min_nm_ = tare_min_nm_.cwiseMin(rest_nm);
    tare_max_nm_ = tare_max_nm_.cwiseMax(rest_nm);
    pose_min_ = pose_min_.cwiseMin(measured_pose);
    pose_max_ = pose_max_.cwiseMax(measured_pose);
    if (++tare_count_ < tare_samples_) return filtered_nm_;
    if (window_at_rest()) {
      offset_nm_ = tare_sum_nm_ / tare_samples_;
      tared_ = true;
    } else if (attempt_ >= settings_.tare_attempts) {
      failed_ = true;
    } else {
      begin_window();  // the patient pushed or the foot moved: the next window
    }
    return filtered_nm_;
  }
  raw_nm_ = -(held_torque_nm - passive_.held_nm(measured_pose) - offset_nm_);
  for (int axis = 0; axis < 3; ++axis)
    filtered_nm_[axis] = filters_[static_cast<std::size_t>(axis)].step(raw_nm_[axis]);
  return filtered_nm_;
}

}  // namespace ankle::core
