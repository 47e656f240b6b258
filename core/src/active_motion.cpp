// The active programs' motion and scoring (active_motion.hpp).
#include "ankle/core/active_motion.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace ankle::core {
namespace {

constexpr std::array<std::string_view, 8> kPhaseNames{
    "positioning", "tare", "contraction", "rest", "stroke", "interactive", "returning", "done"};

}  // namespace

std::string_view to_string(ActivePhase p) noexcept {
  return kPhaseNames[static_cast<std::size_t>(p)];
}

ActiveMotion::ActiveMotion(const ActiveProgram& program) noexcept
    : program_(&program), estimator_(program.estimator()) {
  estimator_.restart();
  if (program.kind() == ActiveKind::isometric) {
    // The zero is taken at the angle held, the patient relaxed there: what a relaxed ankle
    // resists at that angle is not the patient's effort.
    begin_transfer(program.spec().isometric.angle_rad, ActivePhase::tare);
  } else {
    // The zero at neutral (the assessment's), then to the range's negative end (isokinetic) or
    // the patient's turn (the admittance modes).
    phase_ = ActivePhase::tare;
    tare_left_s_ = program.spec().torque.tare_s;
    after_transfer_ = ActivePhase::rest;
  }
}

double ActiveMotion::held_angle_rad() const noexcept {
  return program_ == nullptr ? 0.0 : program_->spec().isometric.angle(angle_index_);
}

double ActiveMotion::patient_torque_nm() const noexcept {
  return program_ == nullptr ? 0.0 : estimator_.filtered_nm()[program_->axis()];
}

int ActiveMotion::push_sign() const noexcept {
  if (program_ == nullptr) return 0;
  if (phase_ == ActivePhase::contraction) return sign_;
  if (phase_ == ActivePhase::interactive) return interactive_.push_sign();
  if (phase_ == ActivePhase::stroke) {
    const IsokineticSpec& s = program_->spec().isokinetic;
    const Contraction c = sign_ > 0 ? s.positive_stroke : s.negative_stroke;
    return c == Contraction::concentric ? sign_ : -sign_;
  }
  return 0;
}

void ActiveMotion::begin_transfer(double to_rad, ActivePhase next) noexcept {
  phase_ = next == ActivePhase::done ? ActivePhase::returning : ActivePhase::positioning;
  after_transfer_ = next;
  transfer_to_rad_ = to_rad;
  phase_t_s_ = 0.0;
  // A foot the patient still moves (an admittance's attempt or plan ending mid-motion) brakes
  // first, within the admittance's acceleration bound: its walls are made for that braking, so
  // it stops inside them. A transfer from that speed within its own 20 °/s² ran the foot on
  // past the wall and the patient's limit (16 °/s at 16°: 6.4° more).
  braking_ = state_.omega != 0.0;
  if (!braking_) plan_transfer();
}

void ActiveMotion::plan_transfer() noexcept {
  const int axis = program_->axis();
  TransferState start;
  start.pose[axis] = state_.angle;
  start.rate_rad_s[axis] = state_.omega;
  Pose target = Pose::Zero();
  target[axis] = transfer_to_rad_;
  transfer_ = Transfer::plan(start, target, TransferLimits{});
  phase_t_s_ = 0.0;
}

void ActiveMotion::brake(double dt_s) noexcept {
  const double dv = program_->admittance().accel_limit_rad_s2 * dt_s;
  if (std::abs(state_.omega) <= dv) {
    state_.omega = state_.accel = 0.0;
    braking_ = false;
    plan_transfer();
    return;
  }
  state_.accel = -std::copysign(program_->admittance().accel_limit_rad_s2, state_.omega);
  state_.omega += state_.accel * dt_s;
  state_.angle += state_.omega * dt_s;
}

void ActiveMotion::begin_rest() noexcept {
  phase_ = ActivePhase::rest;
  phase_t_s_ = 0.0;
}

void ActiveMotion::begin_contraction() noexcept {
  phase_ = ActivePhase::contraction;
  phase_t_s_ = 0.0;
  sign_ = program_->direction_sign(direction_);
  acc_ = {};
  acc_.kind = ActiveKind::isometric;
  acc_.index = index_;
  acc_.sign = sign_;
  acc_.peak_nm = -1e300;
  torque_sum_ = angle_sum_ = speed_sum_ = 0.0;
  samples_ = speed_samples_ = 0;
}

void ActiveMotion::begin_stroke(int sign) noexcept {
  const IsokineticSpec& s = program_->spec().isokinetic;
  phase_ = ActivePhase::stroke;
  phase_t_s_ = 0.0;
  sign_ = sign;
  stroke_from_rad_ = sign > 0 ? -s.negative_rad : s.positive_rad;
  stroke_length_rad_ = s.positive_rad + s.negative_rad;
  stroke_s_ = stroke_length_rad_ / s.speed_rad_s + program_->ramp_s();
  acc_ = {};
  acc_.kind = ActiveKind::isokinetic;
  acc_.index = index_;
  acc_.sign = sign;
  acc_.contraction = sign > 0 ? s.positive_stroke : s.negative_stroke;
  acc_.peak_nm = -1e300;
  torque_sum_ = angle_sum_ = speed_sum_ = 0.0;
  samples_ = speed_samples_ = 0;
}

MotionState ActiveMotion::stroke_state(double t) const noexcept {
  // Cosine ramp up over t_r, constant v, cosine ramp down over t_r: v·(T − t_r) = length.
  const double v = program_->spec().isokinetic.speed_rad_s;
  const double tr = program_->ramp_s();
  const double w = kPi / tr;
  const double big_t = stroke_s_;
  t = std::clamp(t, 0.0, big_t);
  double distance = 0.0, omega = v, accel = 0.0;
  if (t < tr) {
    distance = v / 2.0 * (t - std::sin(w * t) / w);
    omega = v / 2.0 * (1.0 - std::cos(w * t));
    accel = v / 2.0 * w * std::sin(w * t);
  } else if (t <= big_t - tr) {
    distance = v * tr / 2.0 + v * (t - tr);
  } else {
    const double u = big_t - t;  // the mirror of the ramp up
    distance = stroke_length_rad_ - v / 2.0 * (u - std::sin(w * u) / w);
    omega = v / 2.0 * (1.0 - std::cos(w * u));
    accel = -v / 2.0 * w * std::sin(w * u);
  }
  const double s = static_cast<double>(sign_);
  return {stroke_from_rad_ + s * distance, s * omega, s * accel, 0.0};
}

void ActiveMotion::accumulate(const Input& in, double torque) noexcept {
  acc_.at_device_limit = acc_.at_device_limit || in.force_share >= kDeviceLimitShare;
  // Paused mid-stroke, the held foot's samples (the patient pushing on) counted at 0 °/s: the
  // stroke's mean speed read a third of the set one.
  if (!in.full_pace) return;
  const int axis = program_->axis();
  const double push = static_cast<double>(push_sign()) * torque;
  const double angle = in.measured_pose[axis];
  if (push > acc_.peak_nm) {
    acc_.peak_nm = push;
    acc_.time_to_peak_s = phase_t_s_;
    if (acc_.kind == ActiveKind::isokinetic) acc_.angle_rad = angle;
  }
  torque_sum_ += push;
  ++samples_;
  if (acc_.kind == ActiveKind::isometric) {
    angle_sum_ += angle;
    acc_.angle_error_rad = std::max(acc_.angle_error_rad, std::abs(angle - held_angle_rad()));
  } else {
    // The patient's work on the foot in the direction asked: ∫ push·|ω| dt.
    acc_.work_j += push * std::abs(in.measured_rate_rad_s) * in.dtau_s;
    const double tr = program_->ramp_s();
    if (phase_t_s_ >= tr && phase_t_s_ <= stroke_s_ - tr) {
      speed_sum_ += static_cast<double>(sign_) * in.measured_rate_rad_s;
      ++speed_samples_;
    }
  }
}

void ActiveMotion::finish_result(Output& out) noexcept {
  acc_.duration_s = phase_t_s_;
  if (samples_ > 0) {
    acc_.mean_nm = torque_sum_ / samples_;
    if (acc_.kind == ActiveKind::isometric) acc_.angle_rad = angle_sum_ / samples_;
  } else {
    acc_.peak_nm = 0.0;
  }
  if (speed_samples_ > 0) acc_.mean_speed_rad_s = speed_sum_ / speed_samples_;
  if (acc_.kind == ActiveKind::isokinetic && acc_.duration_s > 0.0)
    acc_.mean_power_w = acc_.work_j / acc_.duration_s;
  out.result_ready = true;
  out.result = acc_;
}

void ActiveMotion::next_after_contraction() noexcept {
  const IsometricSpec& s = program_->spec().isometric;
  ++index_;
  if (index_ >= s.contractions_per_direction) {
    index_ = 0;
    ++direction_;
  }
  if (direction_ < program_->direction_count()) {
    begin_rest();
  } else if (angle_index_ + 1 < s.angle_count()) {
    // The next angle: the zero there again, the patient relaxed, then its contractions.
    direction_ = 0;
    ++angle_index_;
    begin_transfer(s.angle(angle_index_), ActivePhase::tare);
  } else {
    begin_transfer(0.0, ActivePhase::done);
  }
}

void ActiveMotion::next_after_stroke() noexcept {
  if (sign_ > 0) {
    begin_stroke(-1);
    return;
  }
  ++index_;
  if (index_ >= program_->spec().isokinetic.repetitions) {
    begin_transfer(0.0, ActivePhase::done);
  } else {
    begin_rest();
  }
}

ActiveMotion::Output ActiveMotion::step(const Input& in) noexcept {
  Output out;
  if (program_ == nullptr || phase_ == ActivePhase::done) return out;
  const double torque = estimator_.step(in.measured_pose, in.held_torque_nm)[program_->axis()];
  const int axis = program_->axis();
  phase_t_s_ += in.dtau_s;
  switch (phase_) {
    case ActivePhase::positioning:
    case ActivePhase::returning: {
      if (braking_) {
        brake(in.dtau_s);
        break;
      }
      const TransferState ts = transfer_.sample(phase_t_s_);
      state_ = {ts.pose[axis], ts.rate_rad_s[axis], ts.accel_rad_s2[axis], 0.0};
      if (phase_t_s_ >= transfer_.duration_s()) {
        state_.omega = state_.accel = 0.0;
        if (after_transfer_ == ActivePhase::done) {
          phase_ = ActivePhase::done;
        } else if (after_transfer_ == ActivePhase::tare) {
          phase_ = ActivePhase::tare;
          phase_t_s_ = 0.0;
          tare_left_s_ = program_->spec().torque.tare_s;
          estimator_.restart();
        } else {
          begin_rest();
        }
      }
      break;
    }
    case ActivePhase::tare:
      // The estimator tares on its own samples; the motion waits for it (and a pause waits).
      if (estimator_.tare_failed()) {
        not_at_rest_ = true;
        begin_transfer(0.0, ActivePhase::done);
      } else if (estimator_.tared()) {
        if (is_admittance(program_->kind())) {
          interactive_.begin(*program_, state_.angle);
          phase_ = ActivePhase::interactive;
          phase_t_s_ = 0.0;
        } else if (program_->kind() == ActiveKind::isometric) {
          begin_contraction();
        } else {
          begin_transfer(-program_->spec().isokinetic.negative_rad, ActivePhase::rest);
        }
      }
      break;
    case ActivePhase::contraction:
      accumulate(in, torque);
      if (phase_t_s_ >= program_->spec().isometric.contraction_s) {
        finish_result(out);
        next_after_contraction();
      }
      break;
    case ActivePhase::rest: {
      const double rest_s = program_->kind() == ActiveKind::isometric
                                ? program_->spec().isometric.rest_s
                                : program_->spec().isokinetic.rest_s;
      if (phase_t_s_ >= rest_s) {
        if (program_->kind() == ActiveKind::isometric)
          begin_contraction();
        else
          begin_stroke(1);
      }
      break;
    }
    case ActivePhase::stroke:
      state_ = stroke_state(phase_t_s_);
      accumulate(in, torque);
      if (phase_t_s_ >= stroke_s_) {
        state_.omega = state_.accel = 0.0;
        finish_result(out);
        next_after_stroke();
      }
      break;
    case ActivePhase::interactive: {
      // The device's torque on the foot: what the legs hold less the offset, i.e. the relaxed
      // ankle's resistance less the patient's torque (patient_torque.hpp).
      const double robot = estimator_.passive().held_nm(in.measured_pose)[axis] - torque;
      const InteractiveMotion::Output o = interactive_.step(
          {in.dtau_s, torque, estimator_.raw_nm()[axis], robot, in.measured_pose[axis],
           in.measured_rate_rad_s, in.force_share, in.full_pace});
      state_ = o.setpoint;
      if (o.result_ready) {
        out.result_ready = true;
        out.result = o.result;
      }
      if (o.finished) begin_transfer(0.0, ActivePhase::done);
      break;
    }
    case ActivePhase::done:
      break;
  }
  out.setpoint = state_;
  return out;
}

}  // namespace ankle::core
