#include "ankle/control/device_guard.hpp"

#include <Eigen/LU>

#include <algorithm>

#include "ankle/canopen/cia402.hpp"
#include "ankle/core/assessment.hpp"

namespace ankle::control {

using canopen::EventKind;

safety::Verdict DeviceGuard::step(canopen::Master& master, double t_s, const Commanded& c,
                                  bool deadman_armed, double last_keepalive_s) noexcept {
  safety::Measurements& m = m_;
  m.t_s = t_s;
  m.emcy = false;
  m.node_rebooted = false;
  m.master_lost = false;
  canopen::MasterEvent e;
  while (master.pop_event(e)) {
    const int slot = master.slot_of(e.node);
    switch (e.kind) {
      case EventKind::emcy:
        if (e.emcy.error_code == canopen::emcy_code::kErrorReset) break;  // its errors cleared
        if (e.emcy.error_code == canopen::emcy_code::kHeartbeatError) {
          // The node lost this master's heartbeat and protected itself.
          if (!m.master_lost) m.master_lost_node = e.node;
          m.master_lost = true;
          break;
        }
        m.emcy = true;
        m.emcy_node = e.node;
        break;
      case EventKind::logged_error:  // still there from before this master started
        if (e.emcy.error_code == canopen::emcy_code::kHeartbeatError ||
            (e.emcy.error_code == 0 &&
             (e.emcy.error_register & canopen::error_register::kCommunication))) {
          if (!m.master_lost) m.master_lost_node = e.node;
          m.master_lost = true;
        } else {
          m.emcy = true;
          m.emcy_node = e.node;
        }
        break;
      case EventKind::boot_up:
        m.node_rebooted = true;
        m.rebooted_node = e.node;
        break;
      case EventKind::heartbeat_lost:
        if (slot >= 0) heartbeat_lost_[static_cast<std::size_t>(slot)] = true;
        break;
      case EventKind::heartbeat_restored:
        if (slot >= 0) heartbeat_lost_[static_cast<std::size_t>(slot)] = false;
        break;
      case EventKind::bus_state:
        if (e.bus == can::BusState::bus_off) bus_off_ = true;
        if (e.bus == can::BusState::restarted || e.bus == can::BusState::error_active)
          bus_off_ = false;
        break;
      case EventKind::transport_error:
        can_error_ = true;
        can_errno_ = e.error.value();
        break;
      case EventKind::transport_restored:
        can_error_ = false;
        break;
      case EventKind::nmt_state:
      case EventKind::pdo_length:  // read from the feedback below, for as long as it lasts
        break;
    }
  }
  m.heartbeat_lost = heartbeat_lost_;
  m.bus_off = bus_off_;
  m.can_error = can_error_;
  m.can_errno = can_errno_;
  for (int slot = 0; slot < master.slot_count(); ++slot) {
    const auto s = static_cast<std::size_t>(slot);
    m.node_operational[s] = master.nmt_state(slot) == canopen::NmtState::operational;
    m.node_ids[s] = master.node_of(slot);
  }

  core::Vec3 actual;
  core::Vec3 leg_velocity;
  for (int i = 0; i < canopen::kDriveCount; ++i) {
    const canopen::DriveFeedback& fb = master.drive(i);
    const auto s = static_cast<std::size_t>(i);
    m.force_n[s] = fb.force_n();
    m.force_valid[s] = fb.force_count > 0;
    m.force_missed_cycles[s] = fb.force_missed_cycles;
    m.drive_effort_n[s] = fb.effort_n();
    // A drive that is not enabled reports no effort, whatever its leg holds (docs/safety.md).
    m.effort_known[s] = fb.effort_count > 0 && canopen::decode_statusword(fb.statusword) ==
                                                   canopen::PowerState::operation_enabled;
    actual[i] = fb.position_m();
    leg_velocity[i] = fb.velocity_m_s();
    m.feedback_missed_cycles[s] = fb.missed_cycles;
    m.drive_fault[s] =
        canopen::decode_statusword(fb.statusword) == canopen::PowerState::fault ||
        canopen::decode_statusword(fb.statusword) == canopen::PowerState::fault_reaction_active;
  }
  m.actual_displacement_m = actual;
  // A PDO of the wrong length, the first of the nodes in slot order (one at a time is named).
  m.pdo_length_fault = false;
  for (int slot = 0; slot <= canopen::kDriveCount && !m.pdo_length_fault; ++slot) {
    const canopen::PdoLengthFault& f =
        slot < canopen::kDriveCount ? master.drive(slot).pdo_length : master.io().pdo_length;
    if (!f.active) continue;
    m.pdo_length_fault = true;
    m.pdo_length_cob_id = f.cob_id;
    m.pdo_expected_bytes = f.expected_bytes;
    m.pdo_received_bytes = f.received_bytes;
    m.pdo_length_leg = static_cast<std::int8_t>(slot < canopen::kDriveCount ? slot : -1);
  }
  core::FkOptions options;
  options.initial_guess = previous_pose_;
  options.stroke = supervisor_.device_limits().stroke;
  const core::FkResult fk = kinematics_.forward(actual, options);
  m.pose_known = fk.ok();  // the supervisor stops on it: a stale pose would hide a motion
  if (fk.ok()) {
    m.measured_pose = fk.pose;
    // The torque the legs hold against the patient, at the pose they hold it in.
    core::Mat3 jacobian;
    (void)kinematics_.inverse(fk.pose, jacobian);
    m.torque_nm =
        core::leg_torque_nm(jacobian, core::Vec3(m.force_n[0], m.force_n[1], m.force_n[2]));
    // The measured speed from the drives' own velocity (0x606C, in TPDO2) through the
    // Jacobian: L̇ = J ω, so ω = J⁻¹ L̇. Each drive measures it on its own clock, so no host
    // timing (a late cycle, an answer that misses its SYNC) can distort it, as positions
    // differenced over the loop's cycle times did (docs/safety.md). A singular J gives a
    // non-finite speed, which the supervisor's check fails closed on.
    m.measured_rate_rad_s = jacobian.inverse() * leg_velocity;
    m.jacobian = jacobian;
    previous_pose_ = fk.pose;
  }
  m.commanded_displacement_m = c.displacement_m;
  m.commanded_leg_velocity_m_s = c.leg_velocity_m_s;
  m.commanded_pose = c.pose;
  m.commanded_rate_rad_s = c.rate_rad_s;
  m.commanded_accel_rad_s2 = c.accel_rad_s2;
  m.in_motion = c.in_motion;
  m.assessing = c.assessing;
  m.active = c.active;
  m.active_bounds = c.active_bounds;
  m.estop = c.estop;
  m.pose_trusted = c.pose_trusted;
  m.homing = c.homing;
  m.homing_bounds = c.homing_bounds;
  m.homing_timed_out = c.homing_timed_out;
  m.homing_refused = c.homing_refused;
  m.strap_open_expected = c.strap_open_expected;
  m.leg_velocity_m_s = leg_velocity;
  // Bit 13 is the homing error of the leg in homing mode only (in CSP it is a following error).
  for (int i = 0; i < canopen::kDriveCount; ++i)
    m.homing_error[static_cast<std::size_t>(i)] =
        c.homing && i == c.homing_bounds.leg &&
        (master.drive(i).statusword & canopen::kStatusHomingError) != 0;
  m.strap_closed = master.io().strap_closed;
  m.stop_pressed = master.io().stop_pressed;
  m.io_known = master.io().count > 0;  // nothing read yet is unknown, not "open"
  m.deadman_armed = deadman_armed;
  m.last_keepalive_s = last_keepalive_s;

  const safety::Verdict v = supervisor_.check(m);
  if (v.action == safety::Action::quick_stop_release_buckle) buckle_released_ = true;
  if (v.latched || v.action == safety::Action::quick_stop ||
      v.action == safety::Action::quick_stop_release_buckle) {
    for (int i = 0; i < canopen::kDriveCount; ++i) {
      const auto s = static_cast<std::size_t>(i);
      const bool faulted =
          canopen::decode_statusword(master.drive(i).statusword) == canopen::PowerState::fault;
      fault_reset_sent_[s] = clearing_faults_ && faulted && !fault_reset_sent_[s];
      const std::uint16_t cw = fault_reset_sent_[s] ? canopen::controlword::kQuickStop |
                                                          canopen::controlword::kFaultReset
                                                    : canopen::controlword::kQuickStop;
      master.hold_drive(i, cw);
    }
  }
  master.set_buckle_powered(!buckle_released_);
  return v;
}

}  // namespace ankle::control
