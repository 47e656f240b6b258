#include "ankle/control/session_engine.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "ankle/canopen/cia402.hpp"
#include "ankle/core/units.hpp"
#include "pause_ramp.hpp"

namespace ankle::control {
namespace {

constexpr std::array<std::string_view, 10> kStateNames = {
    "idle",   "homing",   "moving_to_neutral", "ready",   "running",
    "paused", "stopping", "completed",         "stopped", "aborted"};
constexpr std::array<std::string_view, 8> kCommandNames = {"load",   "home", "start", "pause",
                                                           "resume", "stop", "reset", "disable"};
constexpr std::array<std::string_view, 6> kRejectionNames = {
    "none", "wrong_state", "latched", "hazard_present", "no_plan", "strap_closed"};

bool stops(safety::Action a) {
  return a == safety::Action::quick_stop || a == safety::Action::quick_stop_release_buckle;
}

std::array<double, 3> to_array(const core::Vec3& v) {
  return {v[0], v[1], v[2]};
}

}  // namespace

std::string_view to_string(SessionState s) noexcept {
  return kStateNames[static_cast<std::size_t>(s)];
}
std::string_view to_string(CommandKind k) noexcept {
  return kCommandNames[static_cast<std::size_t>(k)];
}
std::string_view to_string(Rejection r) noexcept {
  return kRejectionNames[static_cast<std::size_t>(r)];
}

SessionEngine::SessionEngine(canopen::Master& master, const core::Kinematics& kinematics,
                             safety::Supervisor& supervisor, double cycle_s,
                             const EngineConfig& config) noexcept
    : master_(master),
      kinematics_(kinematics),
      supervisor_(supervisor),
      cycle_s_(cycle_s),
      config_(config),
      guard_(kinematics, supervisor) {
  // An absolute encoder knows its leg's length from power-on; an incremental one once homed.
  for (int i = 0; i < canopen::kDriveCount; ++i)
    leg_homed_[static_cast<std::size_t>(i)] =
        master.config().bus.legs[static_cast<std::size_t>(i)].absolute_encoder;
}

bool SessionEngine::submit(const Command& command) noexcept {
  return commands_.try_push(command);
}

void SessionEngine::push_event(const LoopEvent& e) noexcept {
  if (!events_.try_push(e)) dropped_events_.fetch_add(1, std::memory_order_relaxed);
  event_doorbell_.ring();
}

LoopEvent SessionEngine::event(EventKind kind, double t_s) const noexcept {
  LoopEvent e;
  e.kind = kind;
  e.t_s = t_s;
  e.session_id = session_id_;
  e.from = e.to = state_;
  return e;
}

void SessionEngine::set_state(SessionState s, double t_s) noexcept {
  if (s == state_) return;
  LoopEvent e = event(EventKind::state_changed, t_s);
  e.to = s;
  state_ = s;
  push_event(e);
}

void SessionEngine::ack(const Command& c, Rejection r, double t_s) noexcept {
  LoopEvent e = event(EventKind::command_ack, t_s);
  e.command_id = c.id;
  e.command = c.kind;
  e.rejection = r;
  push_event(e);
}

double SessionEngine::pause_ramp_for(const core::Plan* plan) const noexcept {
  if (plan == nullptr) return config_.min_pause_ramp_s;
  // Within T_1 where the acceleration limit allows (docs/safety.md), longer only where pausing or
  // resuming would break it: 80 % of the limit, leaving room for the servo's tracking, or
  // hardly more than the plan's own peak for a plan already above that.
  const double budget =
      std::max(0.8 * supervisor_.limits().angular_accel_rad_s2, 1.02 * plan->peak_accel_rad_s2());
  return pause_ramp_length_s(plan->peak_accel_rad_s2(), plan->peak_omega_rad_s(), budget,
                             std::max(config_.min_pause_ramp_s, plan->spec().ramp_s),
                             kMaxPauseRampS);
}

double SessionEngine::assessment_pause_ramp_s() const noexcept {
  // Decelerate from the assessment's speed within its acceleration.
  return std::max(config_.min_pause_ramp_s, core::kPi * assessment_->spec().speed_rad_s /
                                                (2.0 * core::kAssessmentAccelRadS2));
}

core::TransferLimits SessionEngine::transfer_limits() const noexcept {
  if (assessment_ == nullptr) return config_.transfer;
  // A foot held at the end of its range goes back as slowly as it came.
  core::TransferLimits l = config_.transfer;
  l.rate_rad_s = std::min(l.rate_rad_s, assessment_->spec().speed_rad_s);
  l.accel_rad_s2 = std::min(l.accel_rad_s2, core::kAssessmentAccelRadS2);
  return l;
}

void SessionEngine::begin_ramp(double to) noexcept {
  ramp_from_ = scale_;
  ramp_to_ = to;
  ramp_t0_s_ = motion_t_s_;
  // The same length for a partial change as for a full one: a shorter ramp would command
  // the full ramp's s' on a faster plan time, and so more acceleration (worst_ramp_accel).
  ramp_len_s_ = std::max(cycle_s_, pause_ramp_s_);
  ramping_ = true;
  phase_ = program_phase();
}

void SessionEngine::restart_after_stall() noexcept {
  // Through a stall the drives held their last target (a CSP drive does; docs/can.md), so the
  // foot stopped under a moving setpoint. Going on at the setpoint's speed is a step of speed
  // that the position loop overshoots (1.6 times at the simulated ζ 0.15: a 10 °/s approach
  // measured 15.2 °/s, past its mode's bound, with no fault). The motion starts from rest
  // instead: a transfer is planned again from the held pose, a plan, an assessment or an active
  // program resumes along its pause ramp (a pause under way is at rest already).
  switch (phase_) {
    case Phase::transfer:
      setpoint_.rate_rad_s.setZero();
      setpoint_.accel_rad_s2.setZero();
      begin_transfer(transfer_.target(), after_transfer_);
      break;
    case Phase::plan:
    case Phase::assess:
    case Phase::active:
      if (scale_ == 0.0 && !ramping_) break;
      if (ramping_ && ramp_to_ == 0.0) {
        scale_ = scale_rate_ = 0.0;  // pausing: at rest now
        ramping_ = false;
        break;
      }
      scale_ = scale_rate_ = 0.0;
      begin_ramp(1.0);
      break;
    default:
      break;
  }
}

void SessionEngine::begin_transfer(const core::Pose& target, AfterTransfer after) noexcept {
  transfer_ = core::Transfer::plan(setpoint_, target, transfer_limits());
  transfer_t0_s_ = motion_t_s_;
  after_transfer_ = after;
  phase_ = Phase::transfer;
  ramping_ = false;
  scale_ = scale_rate_ = 0.0;
}

bool SessionEngine::all_enabled() const noexcept {
  for (int i = 0; i < canopen::kDriveCount; ++i)
    if (canopen::decode_statusword(master_.drive(i).statusword) !=
        canopen::PowerState::operation_enabled)
      return false;
  return true;
}

void SessionEngine::advance(double t_s) noexcept {
  const double dt = motion_step_s_;
  const safety::Measurements& m = guard_.measurements();
  switch (phase_) {
    case Phase::hold:
      setpoint_.rate_rad_s.setZero();
      setpoint_.accel_rad_s2.setZero();
      break;
    case Phase::enabling:
      // Follow the measured pose until every drive is enabled, so the move starts from it.
      setpoint_ = {m.measured_pose, core::Vec3::Zero(), core::Vec3::Zero()};
      if (all_enabled() && state_ == SessionState::homing) {
        begin_homing(t_s);
      } else if (all_enabled()) {
        begin_transfer(core::Pose::Zero(), AfterTransfer::ready);
      } else if (t_s > enable_deadline_s_) {
        phase_ = Phase::hold;
        set_state(SessionState::idle, t_s);  // the drives refused: nothing moved
      }
      break;
    case Phase::homing:
      advance_homing(t_s);
      break;
    case Phase::transfer: {
      const double u = motion_t_s_ - transfer_t0_s_;
      setpoint_ = transfer_.sample(u);
      if (u >= transfer_.duration_s()) {
        setpoint_.rate_rad_s.setZero();
        setpoint_.accel_rad_s2.setZero();
        phase_ = Phase::hold;
        switch (after_transfer_) {
          case AfterTransfer::ready:
            set_state(SessionState::ready, t_s);
            break;
          case AfterTransfer::stopped:
            set_state(SessionState::stopped, t_s);
            break;
          case AfterTransfer::paused_off_plan:
            off_plan_ = true;
            reversing_ = false;
            set_state(SessionState::paused, t_s);
            break;
          case AfterTransfer::rejoin_plan:
            off_plan_ = false;
            scale_ = 0.0;
            phase_ = program_phase();
            if (state_ == SessionState::running) begin_ramp(1.0);  // not if paused on the way
            break;
        }
      }
      break;
    }
    case Phase::assess:
      update_scale();
      advance_assessment(dt, t_s);
      break;
    case Phase::active:
      update_scale();
      advance_active(dt, t_s);
      break;
    case Phase::plan: {
      update_scale();
      tau_s_ = std::min(plan_->duration_s(), tau_s_ + scale_ * dt);
      const core::MotionState ms = plan_->sample(tau_s_);
      const int axis = plan_->axis();
      setpoint_.pose = plan_->pose(ms.angle);
      setpoint_.rate_rad_s.setZero();
      setpoint_.accel_rad_s2.setZero();
      setpoint_.rate_rad_s[axis] = scale_ * ms.omega;
      setpoint_.accel_rad_s2[axis] = scale_ * scale_ * ms.accel + scale_rate_ * ms.omega;
      const int rep = plan_->cycle_at(tau_s_);
      const bool finished = tau_s_ >= plan_->duration_s();
      repetition_ = finished ? -1 : rep;
      if (finished) {
        phase_ = Phase::hold;
        set_state(SessionState::completed, t_s);
      } else if (!ramping_ && scale_ == 0.0) {
        phase_ = Phase::hold;  // paused at rest on the plan
      }
      break;
    }
  }
}

void SessionEngine::update_scale() noexcept {
  if (!ramping_) {
    scale_rate_ = 0.0;
    return;
  }
  const double u = std::clamp((motion_t_s_ - ramp_t0_s_) / ramp_len_s_, 0.0, 1.0);
  const double d = ramp_to_ - ramp_from_;
  scale_ = ramp_from_ + d * (1.0 - std::cos(core::kPi * u)) / 2.0;
  scale_rate_ = u < 1.0 ? d * core::kPi / (2.0 * ramp_len_s_) * std::sin(core::kPi * u) : 0.0;
  if (u >= 1.0) ramping_ = false;
}

void SessionEngine::advance_assessment(double dt_s, double t_s) noexcept {
  const safety::Measurements& m = guard_.measurements();
  const int axis = assessment_->axis();
  const core::AssessmentMotion::Output out =
      assessment_motion_.step({scale_ * dt_s, m.measured_pose[axis], m.torque_nm[axis]});
  tau_s_ += scale_ * dt_s;
  const core::MotionState& ms = out.setpoint;
  set_one_axis_setpoint(axis, ms);
  if (out.direction_ended) {
    LoopEvent e = event(EventKind::assessment, t_s);
    e.assessment = out.result;
    push_event(e);
  }
  finish_one_axis_step(assessment_motion_.done(), t_s);
}

void SessionEngine::set_one_axis_setpoint(int axis, const core::MotionState& ms) noexcept {
  setpoint_.pose = core::Pose::Zero();
  setpoint_.pose[axis] = ms.angle;
  setpoint_.rate_rad_s.setZero();
  setpoint_.accel_rad_s2.setZero();
  setpoint_.rate_rad_s[axis] = scale_ * ms.omega;
  setpoint_.accel_rad_s2[axis] = scale_ * scale_ * ms.accel + scale_rate_ * ms.omega;
}

void SessionEngine::finish_one_axis_step(bool done, double t_s, SessionState end) noexcept {
  if (done) {
    phase_ = Phase::hold;
    set_state(end, t_s);
  } else if (!ramping_ && scale_ == 0.0) {
    phase_ = Phase::hold;  // paused at rest
  }
}

void SessionEngine::drive_outputs(bool enabled_states) noexcept {
  if (phase_ == Phase::homing) return;  // the homing sequence commands the drives
  for (int i = 0; i < canopen::kDriveCount; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const canopen::DriveFeedback& fb = master_.drive(i);
    const canopen::PowerState ps = canopen::decode_statusword(fb.statusword);
    controlwords_[s] = enabled_states ? canopen::controlword_towards_enabled(ps, controlwords_[s])
                                      : canopen::controlword::kDisableVoltage;
    // Until a drive is enabled, and while the setpoint is not yet being followed, the target
    // is latched to the actual position: enabling never makes it jump.
    const bool follow = ps == canopen::PowerState::operation_enabled && phase_ != Phase::enabling;
    if (follow)
      master_.set_drive_target(i, controlwords_[s], commanded_.displacement_m[i]);
    else
      master_.hold_drive(i, controlwords_[s]);
  }
}

void SessionEngine::react(const safety::Verdict& v, double t_s) noexcept {
  if (v.latched || stops(v.action)) {
    homing_.cancel(t_s);  // a leg in homing mode goes back to CSP
    if (state_ != SessionState::idle && state_ != SessionState::aborted) {
      phase_ = Phase::hold;
      ramping_ = false;
      set_state(SessionState::aborted, t_s);
    }
    // Hold the setpoint where the mechanism is, so nothing jumps after a reset.
    setpoint_ = {guard_.measurements().measured_pose, core::Vec3::Zero(), core::Vec3::Zero()};
    return;
  }
  const bool moving_session = state_ == SessionState::running || state_ == SessionState::paused;
  const bool on_plan = moving_session && plan_ != nullptr;
  if (v.action == safety::Action::reverse_to_neutral && moving_session &&
      (assessment_ != nullptr || active_ != nullptr)) {
    // An assessment met resistance beyond what it measures: it ends, back at neutral. An active
    // program never raises it (its own bounds replace it); should it come, it ends the same way.
    begin_transfer(core::Pose::Zero(), AfterTransfer::stopped);
    set_state(SessionState::stopping, t_s);
  } else if (v.action == safety::Action::reverse_to_neutral && on_plan && !reversing_) {
    reversing_ = true;
    begin_transfer(core::Pose::Zero(), AfterTransfer::paused_off_plan);
    set_state(SessionState::paused, t_s);
  } else if (v.action == safety::Action::pause && state_ == SessionState::running &&
             (phase_ == Phase::plan || phase_ == Phase::assess || phase_ == Phase::active) &&
             !(ramping_ && ramp_to_ == 0.0)) {
    begin_ramp(0.0);
    set_state(SessionState::paused, t_s);
  }
}

void SessionEngine::publish(double t_s) noexcept {
  const safety::Measurements& m = guard_.measurements();
  TelemetrySample s;
  s.cycle = cycle_count_;
  s.t_s = t_s;
  s.plan_t_s = tau_s_;
  s.session_id = session_id_;
  s.state = state_;
  const bool on_plan = state_ == SessionState::running || state_ == SessionState::paused;
  s.repetition = on_plan ? repetition_ : -1;
  s.warmup = plan_ != nullptr && s.repetition >= 0 && s.repetition < plan_->spec().warmup_cycles;
  s.speed_scale = scale_;
  s.planned_pose_rad = to_array(setpoint_.pose);
  s.planned_rate_rad_s = to_array(setpoint_.rate_rad_s);
  s.planned_accel_rad_s2 = to_array(setpoint_.accel_rad_s2);
  s.measured_pose_rad = to_array(m.measured_pose);
  s.measured_rate_rad_s = to_array(m.measured_rate_rad_s);
  s.commanded_displacement_m = to_array(commanded_.displacement_m);
  s.actual_displacement_m = to_array(m.actual_displacement_m);
  s.force_n = m.force_n;
  s.torque_nm = to_array(m.torque_nm);
  if (assessment_ != nullptr && on_plan) {
    s.assessment_sign = static_cast<std::int8_t>(assessment_motion_.sign());
    s.resistance_nm = assessment_motion_.resistance_nm();
  }
  if (active_ != nullptr && on_plan) publish_active(s);
  // Kept past the end, so the session's record can say why it stopped.
  s.not_at_rest = active_ != nullptr && active_motion_.not_at_rest();
  for (int i = 0; i < canopen::kDriveCount; ++i)
    s.statusword[static_cast<std::size_t>(i)] = master_.drive(i).statusword;
  for (int slot = 0; slot <= canopen::kDriveCount; ++slot)
    s.nmt_state[static_cast<std::size_t>(slot)] =
        static_cast<std::uint8_t>(master_.nmt_state(slot));
  s.strap_closed = m.strap_closed;
  s.stop_pressed = m.stop_pressed;
  s.io_known = m.io_known;
  s.homing_needed = !pose_trusted();
  s.buckle_powered = !guard_.buckle_released();
  s.latched = supervisor_.latched();
  s.latched_hazards = supervisor_.latched_mask();
  if (!telemetry_.try_push(s)) dropped_telemetry_.fetch_add(1, std::memory_order_relaxed);
}

void SessionEngine::cycle(double t_s) noexcept {
  // The motions' own clock: one period a cycle, however late the cycle. After a cycle the
  // timer skipped missed periods for, the plan, a ramp or a transfer goes on from where it was
  // instead of jumping by the missed periods' motion, which the drives would chase as a step
  // (a 30 ms stall of the host made a 10 deg/s plan measure over 30 deg/s). Everything that
  // watches the clock (the dead-man, time-outs, the measured speed, telemetry) keeps t_s.
  motion_step_s_ = has_last_t_ ? std::clamp(t_s - last_t_s_, 0.0, cycle_s_) : 0.0;
  motion_t_s_ += motion_step_s_;
  if (has_last_t_ && t_s - last_t_s_ > cycle_s_ + kStallRestartS) restart_after_stall();
  master_.poll(t_s);
  Command c;
  while (commands_.try_pop(c))
    handle(c, t_s);
  if (reset_pending_) continue_reset(t_s);
  const bool estop = estop_requested_.exchange(false, std::memory_order_acq_rel);

  advance(t_s);
  const bool enabled_states = state_ != SessionState::idle && state_ != SessionState::aborted;
  const bool in_motion = state_ == SessionState::running || state_ == SessionState::paused ||
                         state_ == SessionState::stopping ||
                         (state_ == SessionState::moving_to_neutral && phase_ != Phase::enabling);
  core::Mat3 jacobian;
  const core::IkSolution ik = kinematics_.inverse(setpoint_.pose, jacobian);
  commanded_.displacement_m = ik.displacement_m;
  if (active_ != nullptr && config_.drive_stiffness_n_per_m > 0.0 &&
      (state_ == SessionState::running || state_ == SessionState::paused))
    commanded_.displacement_m += deflection_m();
  commanded_.leg_velocity_m_s = jacobian * setpoint_.rate_rad_s;
  commanded_.pose = setpoint_.pose;
  commanded_.rate_rad_s = setpoint_.rate_rad_s;
  commanded_.accel_rad_s2 = setpoint_.accel_rad_s2;
  commanded_.in_motion = in_motion;
  commanded_.assessing = assessment_ != nullptr &&
                         (state_ == SessionState::running || state_ == SessionState::paused ||
                          state_ == SessionState::stopping);
  commanded_.active =
      active_ != nullptr && (state_ == SessionState::running || state_ == SessionState::paused ||
                             state_ == SessionState::stopping);
  if (commanded_.active) commanded_.active_bounds = active_bounds();
  commanded_.estop = estop;
  set_homing_commanded(t_s);
  drive_outputs(enabled_states);

  // The guard overrides the drive commands (quick stop) and the buckle in this same cycle.
  // The dead-man watches a running plan only: what it would do (pause) is under way or done
  // in every other state, and the move to neutral or stopping moves towards neutral, the safe
  // direction.
  const bool watched =
      state_ == SessionState::running && deadman_armed_.load(std::memory_order_acquire);
  const safety::Verdict v =
      guard_.step(master_, t_s, commanded_, watched, keepalive_s_.load(std::memory_order_acquire));
  react(v, t_s);
  master_.send_cycle();

  safety::SafetyEvent se;
  while (supervisor_.pop_event(se)) {
    LoopEvent e = event(EventKind::safety, se.t_s);
    e.safety = se;
    push_event(e);
  }
  publish(t_s);
  last_t_s_ = t_s;
  has_last_t_ = true;
  ++cycle_count_;
}

}  // namespace ankle::control
