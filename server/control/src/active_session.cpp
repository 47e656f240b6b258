// SessionEngine's active programs (session_engine.hpp, docs/training-modes.md): the motion of an
// isometric, isokinetic or admittance-mode program each cycle, its results out as events, its pause
// ramp, the supervisor's bounds for it and its telemetry. Real-time code.
#include <algorithm>
#include <cmath>

#include "ankle/control/session_engine.hpp"
#include "pause_ramp.hpp"

namespace ankle::control {

SessionEngine::Phase SessionEngine::program_phase() const noexcept {
  if (assessment_ != nullptr) return Phase::assess;
  if (active_ != nullptr) return Phase::active;
  return Phase::plan;
}

double SessionEngine::active_pause_ramp_s() const noexcept {
  // Decelerate from the program's fastest, the ramp's own s'·ω on top of the program's s²·θ''
  // (pause_ramp.hpp) at its acceleration bound (the isokinetic ramps' and the admittance's,
  // 45 °/s²). Sized for the speed alone (π·v/(2·a), 0.87 s at 25 °/s) an isotonic stroke paused
  // while its admittance braked commanded more than the device's 60 °/s² and was stopped as
  // acceleration_exceeded. Within 95 % of that limit: the commanded acceleration is what the
  // supervisor checks, and a plan's 80 % would leave the program's own 45 °/s² no room.
  const double alpha = std::max(core::kIsokineticAccelRadS2, core::kAdmittanceAccelRadS2);
  const double omega = active_->speed_limit_rad_s();
  return pause_ramp_length_s(alpha, omega, 0.95 * supervisor_.limits().angular_accel_rad_s2,
                             std::max(config_.min_pause_ramp_s, core::kPi * omega / (2.0 * alpha)),
                             kMaxPauseRampS);
}

safety::ActiveBounds SessionEngine::active_bounds() const noexcept {
  safety::ActiveBounds b;
  b.speed_rad_s = active_->speed_limit_rad_s();
  b.torque_nm = active_->spec().torque_limit_nm;
  b.axis = active_->axis();
  b.spasm_rate_nm_s = active_->spec().spasm_rate_nm_s;
  if (core::is_admittance(active_->kind())) {
    // The admittance's walls: the supervisor's virtual walls are these plus their margin.
    b.positive_rad = active_->admittance().wall_positive_rad;
    b.negative_rad = -active_->admittance().wall_negative_rad;
  } else if (active_->kind() == core::ActiveKind::isometric) {
    const core::IsometricSpec& i = active_->spec().isometric;
    b.positive_rad = b.negative_rad = 0.0;
    for (int k = 0; k < i.angle_count(); ++k) {
      b.positive_rad = std::max(b.positive_rad, i.angle(k));
      b.negative_rad = std::max(b.negative_rad, -i.angle(k));
    }
  } else {
    b.positive_rad = active_->spec().isokinetic.positive_rad;
    b.negative_rad = active_->spec().isokinetic.negative_rad;
  }
  return b;
}

core::Vec3 SessionEngine::deflection_m() const noexcept {
  // A leg pushing out with f sits f/k short of its target (f = k·(target − x)).
  const safety::Measurements& m = guard_.measurements();
  core::Vec3 d;
  for (int i = 0; i < 3; ++i) {
    const auto s = static_cast<std::size_t>(i);
    d[i] = m.force_valid[s] ? m.force_n[s] / config_.drive_stiffness_n_per_m : 0.0;
  }
  return d;
}

void SessionEngine::advance_active(double dt_s, double t_s) noexcept {
  const safety::Measurements& m = guard_.measurements();
  const int axis = active_->axis();
  double force_share = 0.0;
  for (const double f : m.force_n)
    force_share = std::max(force_share, std::abs(f) / supervisor_.limits().force_n);
  const core::ActiveMotion::Output out =
      active_motion_.step({scale_ * dt_s, m.measured_pose, m.torque_nm, m.measured_rate_rad_s[axis],
                           force_share, !ramping_ && scale_ >= 1.0 - 1e-9});
  tau_s_ += scale_ * dt_s;
  const core::MotionState& ms = out.setpoint;
  set_one_axis_setpoint(axis, ms);
  repetition_ = active_motion_.index();
  if (out.result_ready) {
    LoopEvent e = event(EventKind::active, t_s);
    e.active = out.result;
    push_event(e);
  }
  finish_one_axis_step(
      active_motion_.done(), t_s,
      active_motion_.not_at_rest() ? SessionState::stopped : SessionState::completed);
}

void SessionEngine::publish_active(TelemetrySample& s) const noexcept {
  s.active = true;
  s.active_phase = active_motion_.phase();
  s.push_sign = static_cast<std::int8_t>(active_motion_.push_sign());
  s.active_index = active_motion_.index();
  s.patient_torque_nm = active_motion_.patient_torque_nm();
  if (core::is_admittance(active_->kind())) {
    const core::InteractiveMotion& im = active_motion_.interactive();
    s.active_target = im.target_rad();
    s.active_stiffness_nm_rad = im.stiffness_nm_rad();
    s.active_energy_j = im.energy_j();
    s.passivity_damping = im.passivity_damping();
    if (active_->kind() == core::ActiveKind::isotonic) {
      s.resisting = true;
      s.resistance_nm = active_->spec().isotonic.resist_nm;
    }
  } else {
    s.active_target = active_->kind() == core::ActiveKind::isometric
                          ? active_motion_.held_angle_rad()
                          : active_->spec().isokinetic.speed_rad_s;
  }
}

}  // namespace ankle::control
