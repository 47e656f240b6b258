#include "ankle/safety/supervisor.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "ankle/core/limits.hpp"
#include "magnitude.hpp"

namespace ankle::safety {
namespace {

constexpr std::uint64_t bit(Hazard h) {
  return std::uint64_t{1} << static_cast<unsigned>(h);
}

bool latches(Action a) {
  return a == Action::quick_stop || a == Action::quick_stop_release_buckle;
}

// Leg velocities below this are "not moving" for the load-reversal direction test.
constexpr double kMovingLegSpeedMS = 1e-4;

}  // namespace

std::uint32_t Supervisor::compute_force_missing_cycles() const noexcept {
  // The small tolerance keeps 20 ms at 2 ms cycles at 10 cycles, whatever the rounding.
  const double cycles = std::ceil(limits_.force_missing_s / cycle_s_ - 1e-9);
  return cycles > static_cast<double>(kForceMissingCycles)
             ? static_cast<std::uint32_t>(std::min(cycles, 1e9))
             : kForceMissingCycles;
}

bool Supervisor::force_fresh(const Measurements& m, std::size_t leg) const noexcept {
  return m.force_valid[leg] && m.force_missed_cycles[leg] < force_missing_cycles_;
}

bool Supervisor::any_force_blind(const Measurements& m) const noexcept {
  for (std::size_t leg = 0; leg < 3; ++leg)
    if (!force_fresh(m, leg)) return true;
  return false;
}

SafetyLimits SafetyLimits::narrowed_by(const SafetyLimits& p) const noexcept {
  SafetyLimits r = *this;
  r.force_n = std::min(force_n, p.force_n);
  r.fluctuation_std_n = std::min(fluctuation_std_n, p.fluctuation_std_n);
  r.force_rate_n_s = std::min(force_rate_n_s, p.force_rate_n_s);
  r.reversal_n = std::min(reversal_n, p.reversal_n);
  r.tracking_error_m = std::min(tracking_error_m, p.tracking_error_m);
  r.angular_speed_rad_s = std::min(angular_speed_rad_s, p.angular_speed_rad_s);
  r.angular_accel_rad_s2 = std::min(angular_accel_rad_s2, p.angular_accel_rad_s2);
  r.deadman_s = std::min(deadman_s, p.deadman_s);
  r.assessment_speed_rad_s = std::min(assessment_speed_rad_s, p.assessment_speed_rad_s);
  r.assessment_torque_nm = std::min(assessment_torque_nm, p.assessment_torque_nm);
  r.feedback_timeout_s = std::min(feedback_timeout_s, p.feedback_timeout_s);
  r.rom = rom.narrowed_by(p.rom);
  r.stroke = {std::max(stroke.min_m, p.stroke.min_m), std::min(stroke.max_m, p.stroke.max_m)};
  return r;
}

double Supervisor::ForceWindow::std_n() const noexcept {
  const double n = static_cast<double>(count);
  return std::sqrt(std::max(0.0, sum_sq / n - (sum / n) * (sum / n)));
}

Supervisor::Supervisor(const SafetyLimits& limits, double cycle_s)
    : device_limits_(limits),
      limits_(limits),
      window_samples_(std::clamp<std::size_t>(
          static_cast<std::size_t>(std::lround(limits.fluctuation_window_s / cycle_s)), 2,
          kWindowCapacity)),
      cycle_s_(cycle_s) {
  force_missing_cycles_ = compute_force_missing_cycles();
  latched_mask_ = bit(Hazard::restart);
  events_[0] = {0.0, Hazard::restart, 0.0, 0.0, Action::quick_stop, -1, Quantity::none, 0, {}};
  event_count_ = 1;
}

void Supervisor::apply_patient_limits(const SafetyLimits& patient) noexcept {
  limits_ = device_limits_.narrowed_by(patient);
  force_missing_cycles_ = compute_force_missing_cycles();
}

void Supervisor::raise(Verdict& v, const Measurements& m, Hazard h, double value, double limit,
                       Action a, int leg, std::uint16_t cob_id, Quantity q) noexcept {
  const std::uint64_t b = bit(h);
  if (latches(a)) latched_mask_ |= b;
  v.action = std::max(v.action, a);
  if (((previous_mask_ | active_mask_) & b) == 0) {  // one event per onset, not per cycle
    if (event_count_ == kEventCapacity) {
      ++dropped_;
    } else {
      if (h == Hazard::force_fluctuation && limit == limits_.force_rate_n_s)
        q = Quantity::force_rate_n_s;
      if (q == Quantity::none) q = quantity_of(h);
      events_[(event_head_ + event_count_) % kEventCapacity] = {
          m.t_s, h, value, limit, a, static_cast<std::int8_t>(leg), q, cob_id, inputs_};
      ++event_count_;
    }
  }
  active_mask_ |= b;
}

Verdict Supervisor::check(const Measurements& m) noexcept {
  Verdict v;
  previous_mask_ = active_mask_;
  active_mask_ = 0;
  inputs_ = TripInputs{};
  inputs_.cycle_s = m.t_s - last_check_t_s_;
  last_check_t_s_ = m.t_s;
  sample_dt_s_ = std::isfinite(last_cycle_s_) ? std::max(last_cycle_s_, cycle_s_) : cycle_s_;
  last_cycle_s_ = inputs_.cycle_s;
  inputs_.measured_rate_rad_s = largest_magnitude(m.measured_rate_rad_s);
  inputs_.commanded_rate_rad_s = largest_magnitude(m.commanded_rate_rad_s);
  inputs_.force_n =
      std::max({std::abs(m.force_n[0]), std::abs(m.force_n[1]), std::abs(m.force_n[2])});

  // Forces: present at all, then limit, fluctuation (window std and rate), load reversal. A
  // leg whose load cell went quiet is blind, not safe: stop, and refuse to start again until
  // it reports (present()).
  for (int i = 0; i < 3; ++i) {
    const auto s = static_cast<std::size_t>(i);
    ForceWindow& w = windows_[s];
    if (m.force_missed_cycles[s] >= force_missing_cycles_)
      raise(v, m, Hazard::force_missing, static_cast<double>(m.force_missed_cycles[s]) * cycle_s_,
            static_cast<double>(force_missing_cycles_) * cycle_s_, Action::quick_stop, i);
    if (!force_fresh(m, s)) {
      w = ForceWindow{};
      continue;
    }
    const double f = m.force_n[s];
    if (!(std::abs(f) <= limits_.force_n))  // NaN fails closed
      raise(v, m, Hazard::force_over_limit, std::abs(f), limits_.force_n,
            Action::quick_stop_release_buckle, i);
    // In an active program the patient's effort changes the force by design: the spasm
    // check on the torque's rise rate replaces the force-rate limit (check_active).
    if (w.has_last && !m.active) {
      // Over the drives' time between the two readings (sample_dt_s_): a late cycle and the
      // next one read them close together, and a stall's hold shows a cycle after it.
      const double rate = std::abs(f - w.last) / sample_dt_s_;
      if (rate > limits_.force_rate_n_s)
        raise(v, m, Hazard::force_fluctuation, rate, limits_.force_rate_n_s,
              Action::quick_stop_release_buckle, i);
    }
    w.last = f;
    w.has_last = true;
    if (w.count == window_samples_) {
      const double old = w.samples[w.head];
      w.sum -= old;
      w.sum_sq -= old * old;
    } else {
      ++w.count;
    }
    w.samples[w.head] = f;
    w.head = (w.head + 1) % window_samples_;
    w.sum += f;
    w.sum_sq += f * f;
    if (w.count == window_samples_) {
      const double sd = w.std_n();
      if (sd > limits_.fluctuation_std_n)
        raise(v, m, Hazard::force_fluctuation, sd, limits_.fluctuation_std_n,
              Action::quick_stop_release_buckle, i);
    }
    check_stuck(v, m, i, f);
    const double leg_speed = m.commanded_leg_velocity_m_s[i];
    // A patient pushing against the motion is what an active program asks for: its torque
    // bound replaces the load reversal.
    if (m.in_motion && !m.active && std::abs(leg_speed) > kMovingLegSpeedMS) {
      const double against = std::copysign(1.0, leg_speed) * f;
      if (against > limits_.reversal_n)
        raise(v, m, Hazard::load_reversal, against, limits_.reversal_n, Action::reverse_to_neutral,
              i);
    }
  }

  // ROM and stroke: measured always, commanded while moving. While recovering from a latched
  // ROM hazard the bound is where the foot was at the reset, and follows it inwards only.
  if (recovering_) {
    core::RomLimits ratchet = limits_.rom;
    bool outside = false;
    for (const core::Violation& x :
         core::check_pose(limits_.rom, limits_.stroke, m.measured_pose, m.actual_displacement_m)) {
      if (core::unit_of(x.limit) != core::LimitUnit::angle_rad) continue;
      core::rom_bound(ratchet, x.limit) =
          std::min(core::rom_bound(recovery_rom_, x.limit), x.value + kRecoveryToleranceRad);
      outside = true;
    }
    recovery_rom_ = ratchet;
    recovering_ = outside;
  }
  const core::RomLimits& rom_in_force = recovering_ ? recovery_rom_ : limits_.rom;
  auto check_geometry = [&](const core::Vec3& pose, const core::Vec3& displacement) {
    for (const core::Violation& x :
         core::check_pose(rom_in_force, limits_.stroke, pose, displacement)) {
      const bool stroke = core::unit_of(x.limit) == core::LimitUnit::length_m;
      const int leg =
          stroke ? static_cast<int>(x.limit) - static_cast<int>(core::Limit::stroke_leg1) : -1;
      raise(v, m, stroke ? Hazard::stroke_exceeded : Hazard::rom_exceeded, x.value, x.max,
            Action::quick_stop, leg);
    }
  };
  // A pose from legs whose lengths are not known yet (not homed) is no pose: homing's own
  // rules hold meanwhile (homing_checks.cpp).
  const bool pose_checked = m.pose_trusted && !m.homing;
  if (pose_checked) check_geometry(m.measured_pose, m.actual_displacement_m);
  // Without a measured pose the ROM and speed checks above see the past: stop, as for a ROM
  // breach (a wrong reading or a broken mechanism; the strap keeps the foot on the stopped
  // platform). Reset once a pose fits the legs again.
  if (pose_checked && !m.pose_known) raise(v, m, Hazard::pose_unknown, 1, 0, Action::quick_stop);
  if (m.homing)
    check_homing(v, m);
  else
    homing_watch_ = HomingWatch{};
  if (m.in_motion) {
    check_geometry(m.commanded_pose, m.commanded_displacement_m);
    const double speed =
        larger(largest_magnitude(m.measured_rate_rad_s), largest_magnitude(m.commanded_rate_rad_s));
    // The way back from beyond a ROM limit is supervised at low speed, and so is an
    // assessment.
    double speed_limit = limits_.angular_speed_rad_s;
    if (recovering_) speed_limit = std::min(speed_limit, kRecoverySpeedRadS);
    if (m.assessing) speed_limit = std::min(speed_limit, limits_.assessment_speed_rad_s);
    if (!(speed <= speed_limit))
      raise(v, m, Hazard::speed_exceeded, speed, speed_limit, Action::quick_stop);
    const double accel = largest_magnitude(m.commanded_accel_rad_s2);
    if (!(accel <= limits_.angular_accel_rad_s2))
      raise(v, m, Hazard::acceleration_exceeded, accel, limits_.angular_accel_rad_s2,
            Action::quick_stop);
    for (int i = 0; i < 3; ++i) {
      const double e = std::abs(m.commanded_displacement_m[i] - m.actual_displacement_m[i]);
      if (!(e <= limits_.tracking_error_m))
        raise(v, m, Hazard::tracking_error, e, limits_.tracking_error_m, Action::quick_stop, i);
    }
  }

  // An assessment stops at its threshold: a torque past its bound means it did not.
  if (m.assessing) {
    const double torque = largest_magnitude(m.torque_nm);
    if (!(torque <= limits_.assessment_torque_nm))  // NaN fails closed
      raise(v, m, Hazard::torque_over_limit, torque, limits_.assessment_torque_nm,
            Action::quick_stop_release_buckle);
  }

  if (m.active)
    check_active(v, m);
  else
    active_watch_ = ActiveWatch{};  // a program's first cycle has no last one

  // CANopen services and the I/O node.
  for (int i = 0; i < 3; ++i)
    if (m.drive_fault[static_cast<std::size_t>(i)])
      raise(v, m, Hazard::drive_fault, i + 1, 0, Action::quick_stop_release_buckle, i);
  if (m.emcy) raise(v, m, Hazard::emcy, m.emcy_node, 0, Action::quick_stop_release_buckle);
  for (std::size_t i = 0; i < kNodeSlots; ++i)
    if (m.heartbeat_lost[i])
      raise(v, m, Hazard::heartbeat_loss, static_cast<double>(i + 1), 0,
            Action::quick_stop_release_buckle, i < 3 ? static_cast<int>(i) : -1);
  if (m.node_rebooted)
    raise(v, m, Hazard::node_reboot, m.rebooted_node, 0, Action::quick_stop_release_buckle);
  if (m.bus_off) raise(v, m, Hazard::bus_off, 1, 0, Action::quick_stop_release_buckle);
  // The master's frames may not reach the drives now: its own stop may not either, and the
  // nodes' heartbeat consumers stop them; the latch keeps the master from moving them again.
  if (m.can_error)
    raise(v, m, Hazard::can_error, m.can_errno, 0, Action::quick_stop_release_buckle);
  if (m.master_lost)
    raise(v, m, Hazard::master_loss, m.master_lost_node, 0, Action::quick_stop_release_buckle);
  for (std::size_t i = 0; i < kNodeSlots; ++i)
    if (!m.node_operational[i])
      raise(v, m, Hazard::node_not_operational, m.node_ids[i], 0, Action::quick_stop_release_buckle,
            i < 3 ? static_cast<int>(i) : -1);
  for (int i = 0; i < 3; ++i) {
    const double missed_s =
        static_cast<double>(m.feedback_missed_cycles[static_cast<std::size_t>(i)]) * cycle_s_;
    if (missed_s > limits_.feedback_timeout_s)
      raise(v, m, Hazard::feedback_timeout, missed_s, limits_.feedback_timeout_s,
            Action::quick_stop_release_buckle, i);
  }
  if (m.pdo_length_fault)
    raise(v, m, Hazard::pdo_length, m.pdo_received_bytes, m.pdo_expected_bytes, Action::quick_stop,
          m.pdo_length_leg, m.pdo_length_cob_id);
  if (m.estop) raise(v, m, Hazard::estop, 1, 0, Action::quick_stop);
  if (m.io_known && m.stop_pressed)
    raise(v, m, Hazard::stop_button, 1, 0, Action::quick_stop_release_buckle);
  if (pose_checked && m.io_known && !m.strap_closed && !m.strap_open_expected)
    raise(v, m, Hazard::strap_opened, 0, 1, Action::quick_stop);

  // Dead-man: no keep-alive from the controlling client during a session's motion.
  if (m.in_motion && m.deadman_armed && m.t_s - m.last_keepalive_s > limits_.deadman_s)
    raise(v, m, Hazard::deadman, m.t_s - m.last_keepalive_s, limits_.deadman_s, Action::pause);

  v.latched = latched();
  return v;
}

bool Supervisor::present(Hazard h, const Measurements& m) const noexcept {
  switch (h) {
    case Hazard::force_over_limit:
      return std::any_of(m.force_n.begin(), m.force_n.end(),
                         [this](double f) { return !(std::abs(f) <= limits_.force_n); });
    case Hazard::force_fluctuation:
      return std::any_of(windows_.begin(), windows_.end(), [this](const ForceWindow& w) {
        return w.count >= 2 && w.std_n() > limits_.fluctuation_std_n;
      });
    case Hazard::rom_exceeded:
    case Hazard::stroke_exceeded:
      return m.pose_trusted && !core::check_pose(limits_.rom, limits_.stroke, m.measured_pose,
                                                 m.actual_displacement_m)
                                    .empty();
    case Hazard::speed_exceeded:
      return !(largest_magnitude(m.measured_rate_rad_s) <= limits_.angular_speed_rad_s);
    case Hazard::drive_fault:
    case Hazard::emcy:
      return std::any_of(m.drive_fault.begin(), m.drive_fault.end(), [](bool b) { return b; });
    case Hazard::heartbeat_loss:
      return std::any_of(m.heartbeat_lost.begin(), m.heartbeat_lost.end(),
                         [](bool b) { return b; });
    case Hazard::bus_off:
      return m.bus_off;
    case Hazard::can_error:
      return m.can_error;
    case Hazard::pose_unknown:
      return m.pose_trusted && !m.pose_known;
    case Hazard::master_loss:  // over once every node is operational again
    case Hazard::node_not_operational:
      return std::any_of(m.node_operational.begin(), m.node_operational.end(),
                         [](bool b) { return !b; });
    case Hazard::stop_button:
      return !m.io_known || m.stop_pressed;
    case Hazard::strap_opened:
      return !m.io_known || (m.pose_trusted && !m.strap_open_expected && !m.strap_closed);
    case Hazard::restart:  // cleared by reset, once the I/O node and every load cell reported
    case Hazard::force_missing:
      return (h == Hazard::restart && !m.io_known) || any_force_blind(m);
    case Hazard::pdo_length:
      return m.pdo_length_fault;
    case Hazard::feedback_timeout:
      return std::any_of(m.feedback_missed_cycles.begin(), m.feedback_missed_cycles.end(),
                         [this](std::uint32_t n) {
                           return static_cast<double>(n) * cycle_s_ > limits_.feedback_timeout_s;
                         });
    case Hazard::load_cell_stuck:
      return std::any_of(stuck_.begin(), stuck_.end(), [](const StuckWatch& w) { return w.stuck; });
    default:
      return false;  // events that are over once they happened; restart is cleared by reset
  }
}

ResetResult Supervisor::reset(const Measurements& m) noexcept {
  if (latched_mask_ == 0) return ResetResult::nothing_to_reset;
  // A foot resting just beyond a ROM limit (the servo's overshoot at a peak) would otherwise
  // keep the fault for ever: the only way out, back to neutral, reduces the violation. Such a
  // reset is allowed when nothing but ROM is violated, by at most kMaxRecoverableRad, and the
  // move back is supervised (bound ratcheting inwards, low speed).
  const core::Violations now =
      m.pose_trusted
          ? core::check_pose(limits_.rom, limits_.stroke, m.measured_pose, m.actual_displacement_m)
          : core::Violations{};
  const bool recoverable =
      !now.empty() && std::all_of(now.begin(), now.end(), [](const core::Violation& x) {
        return core::unit_of(x.limit) == core::LimitUnit::angle_rad &&
               x.value - x.max <= kMaxRecoverableRad;
      });
  for (std::size_t h = 0; h < kHazardCount; ++h) {
    if ((latched_mask_ >> h) & 1U) {
      const auto hazard = static_cast<Hazard>(h);
      if (hazard == Hazard::rom_exceeded && recoverable) continue;
      if (present(hazard, m)) return ResetResult::hazard_present;
    }
  }
  recovering_ = recoverable;
  recovery_rom_ = limits_.rom;
  for (const core::Violation& x : now)
    core::rom_bound(recovery_rom_, x.limit) = x.value + kRecoveryToleranceRad;
  latched_mask_ = 0;
  active_mask_ = previous_mask_ = 0;
  for (ForceWindow& w : windows_)
    w = ForceWindow{};
  for (StuckWatch& w : stuck_)
    w = StuckWatch{};
  active_watch_ = ActiveWatch{};
  return ResetResult::ok;
}

bool Supervisor::pop_event(SafetyEvent& e) noexcept {
  if (event_count_ == 0) return false;
  e = events_[event_head_];
  event_head_ = (event_head_ + 1) % kEventCapacity;
  --event_count_;
  return true;
}

}  // namespace ankle::safety
