// The admittance modes' interactive part and its scoring (interactive_motion.hpp).
#include "ankle/core/interactive_motion.hpp"

#include <algorithm>
#include <cmath>

namespace ankle::core {
namespace {

/// Below this virtual speed the foot is still (isotonic strokes, the dead band's hold).
constexpr double kStillRadS = deg_to_rad(0.5);
/// A stroke ends when the foot turns, or has been still this long.
constexpr double kStrokeEndStillS = 0.3;
/// Assist-as-needed ends when the plan is over and the foot is this close to its end.
constexpr double kPlanEndRad = deg_to_rad(0.5);

}  // namespace

void InteractiveMotion::begin(const ActiveProgram& program, double angle_rad) noexcept {
  program_ = &program;
  admittance_ = Admittance(program.admittance());
  admittance_.reset(angle_rad);
  observer_.reset();
  extra_damping_ = 0.0;
  t_s_ = phase_t_s_ = still_s_ = 0.0;
  target_rad_ = angle_rad;
  sign_ = index_ = direction_ = 0;
  strokes_[0] = strokes_[1] = 0;
  open_ = false;
  if (program.kind() == ActiveKind::active_rom) start_result(program.direction_sign(0));
  if (program.kind() == ActiveKind::assist_as_needed) start_result(1);
}

void InteractiveMotion::start_result(int sign) noexcept {
  acc_ = {};
  acc_.kind = program_->kind();
  acc_.sign = sign;
  acc_.index = index_;
  acc_.peak_nm = -1e300;
  acc_.angle_rad = program_->kind() == ActiveKind::isotonic ? admittance_.state().angle : 0.0;
  acc_.stiffness_min_nm_rad = 1e300;
  torque_sum_ = speed_sum_ = steady_push_sum_ = error_sq_sum_ = stiffness_sum_ = 0.0;
  samples_ = speed_samples_ = 0;
  phase_t_s_ = 0.0;
  sign_ = sign;
  open_ = true;
}

void InteractiveMotion::accumulate(const Input& in) noexcept {
  acc_.at_device_limit = acc_.at_device_limit || in.force_share >= kDeviceLimitShare;
  if (!in.full_pace) return;  // as ActiveMotion's: a pause's held foot is not the stroke's
  const double s = static_cast<double>(acc_.sign);
  const double push = s * in.torque_nm;
  if (push > acc_.peak_nm) {
    acc_.peak_nm = push;
    acc_.time_to_peak_s = phase_t_s_;
  }
  torque_sum_ += push;
  ++samples_;
  const MotionState& v = admittance_.state();
  switch (program_->kind()) {
    case ActiveKind::isotonic: {
      acc_.angle_rad =
          s > 0 ? std::max(acc_.angle_rad, in.angle_rad) : std::min(acc_.angle_rad, in.angle_rad);
      acc_.work_j += push * std::abs(in.rate_rad_s) * in.dtau_s;
      // The speed compared with the prediction where the virtual dynamics are steady (not
      // accelerating, braking at a wall or held at the speed bound).
      const AdmittanceParameters& p = admittance_.parameters();
      if (std::abs(v.accel) < 0.05 * p.accel_limit_rad_s2 && !admittance_.at_wall() &&
          std::abs(v.omega) < 0.95 * p.speed_limit_rad_s && std::abs(v.omega) > kStillRadS) {
        speed_sum_ += s * in.rate_rad_s;
        steady_push_sum_ += push;
        ++speed_samples_;
      }
      break;
    }
    case ActiveKind::assist_as_needed: {
      acc_.work_j += std::max(0.0, in.torque_nm * in.rate_rad_s) * in.dtau_s;
      acc_.robot_work_j += std::max(0.0, in.robot_torque_nm * in.rate_rad_s) * in.dtau_s;
      const double e = in.angle_rad - target_rad_;
      acc_.angle_error_rad = std::max(acc_.angle_error_rad, std::abs(e));
      error_sq_sum_ += e * e;
      const double k = stiffness_nm_rad();
      stiffness_sum_ += k;
      acc_.stiffness_min_nm_rad = std::min(acc_.stiffness_min_nm_rad, k);
      acc_.stiffness_max_nm_rad = std::max(acc_.stiffness_max_nm_rad, k);
      break;
    }
    case ActiveKind::active_rom:
      acc_.angle_rad = std::max(acc_.angle_rad, s * in.angle_rad);
      break;
    default:
      break;
  }
}

void InteractiveMotion::finish_result(Output& out) noexcept {
  acc_.duration_s = phase_t_s_;
  if (samples_ > 0) {
    acc_.mean_nm = torque_sum_ / samples_;
    acc_.tracking_rms_rad = std::sqrt(error_sq_sum_ / samples_);
    acc_.stiffness_mean_nm_rad = stiffness_sum_ / samples_;
  } else {
    acc_.peak_nm = 0.0;
  }
  if (acc_.stiffness_min_nm_rad > acc_.stiffness_max_nm_rad) acc_.stiffness_min_nm_rad = 0.0;
  if (speed_samples_ > 0) {
    const AdmittanceParameters& p = admittance_.parameters();
    acc_.mean_speed_rad_s = speed_sum_ / speed_samples_;
    acc_.predicted_speed_rad_s =
        std::clamp((steady_push_sum_ / speed_samples_ - p.resist_nm) / p.damping_nm_s_rad, 0.0,
                   p.speed_limit_rad_s);
  }
  if (acc_.duration_s > 0.0) acc_.mean_power_w = acc_.work_j / acc_.duration_s;
  const double all = acc_.work_j + acc_.robot_work_j;
  if (program_->kind() == ActiveKind::assist_as_needed)
    acc_.patient_share = all > 0.0 ? acc_.work_j / all : 0.0;
  if (program_->kind() == ActiveKind::active_rom)
    acc_.passive_rom_rad = program_->passive_rom_rad(acc_.sign);
  out.result_ready = true;
  out.result = acc_;
  open_ = false;
}

void InteractiveMotion::step_isotonic(const Input& in, Output& out) noexcept {
  const MotionState& v = admittance_.state();
  const int moving = v.omega > kStillRadS ? 1 : (v.omega < -kStillRadS ? -1 : 0);
  still_s_ = moving == 0 ? still_s_ + in.dtau_s : 0.0;
  if (open_) {
    accumulate(in);
    if (moving == -acc_.sign || still_s_ >= kStrokeEndStillS) {
      const double travelled = std::abs(acc_.angle_rad - stroke_start_rad_);
      if (travelled >= kMinStrokeRad) {
        int& n = strokes_[acc_.sign > 0 ? 0 : 1];
        acc_.index = n++;
        finish_result(out);
      }
      open_ = false;
      sign_ = 0;
    }
  }
  if (!open_ && moving != 0) {
    stroke_start_rad_ = v.angle;
    start_result(moving);
  }
  const IsotonicSpec& s = program_->spec().isotonic;
  out.finished =
      (strokes_[0] >= s.repetitions && strokes_[1] >= s.repetitions) || t_s_ >= s.duration_s;
}

void InteractiveMotion::step_assist(const Input& in, Output& out) noexcept {
  const Plan& plan = *program_->plan();
  const AssistSpec& s = program_->spec().assist;
  const MotionState ref = plan.sample(t_s_);
  target_rad_ = ref.angle;
  // Lower K while the patient leads the plan, raise it while they fall behind.
  const double along = ref.omega > 0.0 ? 1.0 : (ref.omega < 0.0 ? -1.0 : 0.0);
  const double e = in.angle_rad - ref.angle;
  const double ahead = along != 0.0 ? along * e : -std::abs(e);
  double k = stiffness_nm_rad();
  const double rate = std::min(1.0, s.adapt_per_s * in.dtau_s);
  if (ahead < -s.behind_rad)
    k += rate * (s.max_stiffness_nm_rad - k);
  else if (ahead > 0.0)
    k -= rate * (k - s.min_stiffness_nm_rad);
  admittance_.set_stiffness(k);
  const int cycle = plan.cycle_at(t_s_);
  if (cycle != index_ && open_) {
    finish_result(out);
    index_ = cycle;
    start_result(1);
  }
  if (open_) accumulate(in);
  const bool over = t_s_ >= plan.duration_s();
  const bool settled = std::abs(in.angle_rad - ref.angle) <= kPlanEndRad;
  if (open_ && over && (settled || t_s_ >= 1.1 * plan.duration_s())) {
    finish_result(out);
    out.finished = true;
  }
}

void InteractiveMotion::step_rom(const Input& in, Output& out) noexcept {
  accumulate(in);
  if (phase_t_s_ < program_->spec().rom.attempt_s) return;
  finish_result(out);
  ++direction_;
  if (direction_ >= program_->direction_count()) {
    out.finished = true;
    sign_ = 0;
    return;
  }
  index_ = direction_;
  start_result(program_->direction_sign(direction_));
}

InteractiveMotion::Output InteractiveMotion::step(const Input& in) noexcept {
  Output out;
  if (program_ == nullptr) return out;
  t_s_ += in.dtau_s;
  phase_t_s_ += in.dtau_s;
  switch (program_->kind()) {
    case ActiveKind::isotonic:
      step_isotonic(in, out);
      break;
    case ActiveKind::assist_as_needed:
      step_assist(in, out);
      break;
    default:
      step_rom(in, out);
      break;
  }
  // The observer on the patient's physical port (the unfiltered torque: the filter's lag is
  // part of what it watches) and the moving reference's; its controller's damping
  // goes into this step and what it dissipated is credited back.
  const MotionState& v = admittance_.state();
  const double k = stiffness_nm_rad();
  const double reference_power =
      program_->kind() == ActiveKind::assist_as_needed
          ? k * (target_rad_ - v.angle) * program_->plan()->sample(t_s_).omega
          : 0.0;
  const PassivityObserver::Verdict pv =
      observer_.step(in.raw_torque_nm, in.rate_rad_s, reference_power, in.dtau_s,
                     10.0 * program_->stability_limits().damping_bound_nm_s_rad(
                                program_->admittance().inertia_kg_m2));
  extra_damping_ = pv.extra_damping_nm_s_rad;
  const double reference = program_->kind() == ActiveKind::assist_as_needed ? target_rad_ : 0.0;
  out.setpoint = admittance_.step(in.torque_nm, reference, in.dtau_s, extra_damping_);
  observer_.credit(extra_damping_ * out.setpoint.omega * out.setpoint.omega * in.dtau_s);
  if (pv.stop && !out.finished) {
    if (open_) {
      acc_.passivity_stop = true;
      finish_result(out);
      out.result.passivity_stop = true;
    }
    out.finished = true;
  }
  if (program_->kind() != ActiveKind::assist_as_needed) target_rad_ = out.setpoint.angle;
  return out;
}

}  // namespace ankle::core
