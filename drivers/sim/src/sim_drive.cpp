// SimDrive (sim_drive.hpp): its objects, their value checks, the power state machine and the
// drive's own loop.
#include "sim_drive.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "ankle/sim/faults.hpp"
#include "ankle/sim/shipped_eds.hpp"
#include "node_objects.hpp"

namespace ankle::sim {

using canopen::PowerState;
using canopen::SdoAbort;
using Access = ObjectDictionary::Access;
using detail::value_of;
namespace error_register = canopen::error_register;

namespace {
constexpr std::uint16_t kIndexErrorCode = 0x603F, kIndexModeDisplay = 0x6061,
                        kIndexSoftwareLimits = 0x607D, kIndexPolarity = 0x607E,
                        kIndexProfileDecel = 0x6084, kIndexQuickStopDecel = 0x6085,
                        kIndexInterpolationPeriod = 0x60C2, kIndexSupportedModes = 0x6502;
constexpr std::uint16_t kStatusInternalLimit = 0x0800, kStatusFollowsCommand = 0x1000;
constexpr std::uint8_t kPositionPolarity = 0x80, kVelocityPolarity = 0x40;
constexpr std::int8_t kModeHoming = 6;
// Homing (CiA 402 §6.4, sim_drive_homing.cpp): on the limit switches (17/18), on them and the
// index pulse (1/2), and, with an absolute encoder only, on the current position (35/37).
constexpr std::uint16_t kIndexHomingMethod = 0x6098;
constexpr std::uint16_t kControlHomingStart = 0x0010;

/// The modes this drive has: none (0), homing (6) and cyclic synchronous position (8).
/// Profile position (1) needs 0x6081/0x6083, which it does not have.
bool supported_mode(std::int8_t mode) {
  return mode == 0 || mode == kModeHoming || mode == canopen::kModeCyclicSynchronousPosition;
}

/// 0x60C2 for a period in µs: value × 10^index s with the coarsest exact index.
std::pair<std::uint8_t, std::int8_t> interpolation_period(std::uint32_t period_us) {
  std::uint32_t unit_us = 1000000;
  for (std::int8_t index = 0; index >= -6; --index, unit_us /= 10)
    if (period_us % unit_us == 0 && period_us / unit_us <= 255)
      return {static_cast<std::uint8_t>(period_us / unit_us), index};
  unit_us = 1;
  for (std::int8_t index = -6; index <= 0; ++index, unit_us *= 10)
    if ((period_us + unit_us / 2) / unit_us <= 255)
      return {static_cast<std::uint8_t>((period_us + unit_us / 2) / unit_us), index};
  return {255, 0};
}
}  // namespace

SimDrive::SimDrive(std::uint8_t id, const ServoParameters& servo, double quick_stop_decel_m_s2,
                   const core::StrokeLimits& stroke, const canopen::DriveUnits& units,
                   const HomingSensors& sensors, bool absolute_encoder)
    : SimNode(id, drive_eds()),
      sensors(sensors),
      servo_(servo),
      default_decel_m_s2_(quick_stop_decel_m_s2),
      stroke_(stroke),
      units_(units),
      mounting_(units.inverted ? -1.0 : 1.0),
      absolute_encoder_(absolute_encoder) {}

std::int32_t SimDrive::increments(double m) const noexcept {
  constexpr double max = std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(
      std::lround(std::clamp(m * units_.increments_per_m * mounting_, -max, max)));
}

double SimDrive::metres(double increments) const noexcept {
  return increments / units_.increments_per_m * mounting_;
}

void SimDrive::add_objects() {
  // The dictionary is the EDS's (ankle-sim-drive.eds). What the simulator is configured with
  // replaces its defaults, as a drive's stored parameters would: the leg's travel as software
  // position limits and the stop decelerations, in its increments (a drive mounted the other way
  // round has its travel the other way round too); and a quirk the modes it reports.
  ObjectDictionary& o = od();
  if (quirks().supported_drive_modes)
    o.set<std::uint32_t>({kIndexSupportedModes, 0}, *quirks().supported_drive_modes);
  const std::int32_t a = increments(stroke_.min_m), b = increments(stroke_.max_m);
  o.set<std::int32_t>({kIndexSoftwareLimits, 1}, std::min(a, b));
  o.set<std::int32_t>({kIndexSoftwareLimits, 2}, std::max(a, b));
  const auto decel =
      static_cast<std::uint32_t>(std::lround(default_decel_m_s2_ * units_.increments_per_m));
  o.set<std::uint32_t>({kIndexProfileDecel, 0}, decel);
  o.set<std::uint32_t>({kIndexQuickStopDecel, 0}, decel);
  interpolation_period_set_ = false;
  derive_interpolation_period();
  state = PowerState::switch_on_disabled;
  previous_controlword_ = 0;
  limited_ = false;
  homed_ = false;
  search_ = {};
  publish();
}

std::error_code SimDrive::check_download(ObjectAddress a, std::span<const std::uint8_t> data) {
  const bool ok = [&] {
    switch (a.index) {
      case canopen::kIndexModesOfOperation:
        return supported_mode(value_of<std::int8_t>(data));
      case kIndexPolarity:
        return (data[0] & ~(kPositionPolarity | kVelocityPolarity)) == 0;
      case kIndexHomingMethod: {  // on the current position only with an absolute encoder
        const auto v = value_of<std::int8_t>(data);
        return v == 1 || v == 2 || v == 17 || v == 18 ||
               ((v == 35 || v == 37) && absolute_encoder_);
      }
      default:
        return true;
    }
  }();
  return ok ? std::error_code{} : SdoAbort::value_range;
}

void SimDrive::on_written(ObjectAddress a, std::vector<can::Frame>& out) {
  switch (a.index) {
    case canopen::kIndexControlword:
      apply_controlword(out);
      break;
    case canopen::kIndexModesOfOperation:
      apply_mode();
      break;
    case 0x1006:
      derive_interpolation_period();
      break;
    case kIndexInterpolationPeriod:
      interpolation_period_set_ = true;
      break;
    case kIndexPolarity:
      publish();
      break;
    default:
      break;
  }
}

void SimDrive::derive_interpolation_period() {
  if (interpolation_period_set_) return;
  const auto [value, index] = interpolation_period(od().get<std::uint32_t>({0x1006, 0}));
  od().set<std::uint8_t>({kIndexInterpolationPeriod, 1}, value);
  od().set<std::int8_t>({kIndexInterpolationPeriod, 2}, index);
}

double SimDrive::cycle_s() const {
  return od().get<std::uint8_t>({kIndexInterpolationPeriod, 1}) *
         std::pow(10.0, od().get<std::int8_t>({kIndexInterpolationPeriod, 2}));
}

void SimDrive::apply_mode() {
  const auto mode = od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0});
  // A mode it does not have (only an RPDO can bring one) leaves the mode as it was.
  if (supported_mode(mode) && !quirks().ignores_mode) {
    if (mode != od().get<std::int8_t>({kIndexModeDisplay, 0})) search_ = {};
    od().set<std::int8_t>({kIndexModeDisplay, 0}, mode);
  }
  publish();
}

void SimDrive::apply_controlword(std::vector<can::Frame>& out) {
  const auto cw = od().get<std::uint16_t>({canopen::kIndexControlword, 0});
  const PowerState before = state;
  if (state != PowerState::fault_reaction_active)  // it ends by itself, at rest
    state = canopen::next_power_state(state, cw, previous_controlword_);
  previous_controlword_ = cw;
  if (before == PowerState::fault && state != PowerState::fault) {
    clear_error(out, error_register::kGeneric | error_register::kCurrent);
    od().set<std::uint16_t>({kIndexErrorCode, 0}, 0);
  }
  if (before == PowerState::operation_enabled && state == PowerState::quick_stop_active)
    begin_quick_stop("quick stop commanded");
  if (state == PowerState::operation_enabled && before != PowerState::operation_enabled) {
    // Enable latches the target to the actual position: no jump.
    od().set<std::int32_t>({canopen::kIndexTargetPosition, 0}, actual_increments());
    homed_ = false;
    search_ = {};
  }
  if (state != PowerState::operation_enabled) search_ = {};
  const bool start = (cw & kControlHomingStart) && !(previous_homing_cw_ & kControlHomingStart);
  const bool halt = !(cw & kControlHomingStart) && (previous_homing_cw_ & kControlHomingStart);
  if (state == PowerState::operation_enabled && homing()) {
    if (start) start_homing();
    if (halt) search_.interrupt();
  }
  previous_homing_cw_ = cw;
  publish();
}

bool SimDrive::homing() const {
  return od().get<std::int8_t>({kIndexModeDisplay, 0}) == kModeHoming;
}

void SimDrive::fault(std::vector<can::Frame>& out, std::uint16_t code) {
  state = PowerState::fault;
  od().set<std::uint16_t>({kIndexErrorCode, 0}, code);
  publish();
  raise_error(out, code, error_register::kGeneric | error_register::kCurrent, {id(), 0, 0, 0, 0});
}

void SimDrive::set_force(double n) {
  force_n = n;
  od().set<std::int16_t>(
      {canopen::kIndexLoadCellForce, 0},
      static_cast<std::int16_t>(std::clamp(std::lround(n * 10), -32768L, 32767L)));
}

void SimDrive::set_effort(double leg_load_n) {
  constexpr double sliding_m_s = 0.0005;
  const double v = servo_.velocity_m_s();
  // Only an energised motor holds the load: a drive switched off carries no current (its brake
  // holds the leg), and its torque actual is 0.
  if (!energised())
    effort_n = 0.0;
  else
    effort_n = std::abs(v) > sliding_m_s
                   ? leg_load_n + std::copysign(kFrictionN, v)
                   : std::clamp(effort_n, leg_load_n - kFrictionN, leg_load_n + kFrictionN);
  od().set<std::int16_t>(
      {canopen::kIndexTorqueActual, 0},
      static_cast<std::int16_t>(
          std::clamp(std::lround(effort_n / kEffortNewtonPerUnit * mounting_), -32768L, 32767L)));
}

void SimDrive::reboot(std::vector<can::Frame>& out) {
  const double x = servo_.position_m();
  power_on(out);
  servo_.reset(x);  // the mechanism stays where it is
}

bool SimDrive::hold_through_late_sync(double now, double period) {
  const bool awake =
      last_step_s_ >= 0.0 && now - last_step_s_ <= 1.1 * std::max(kAwakeGapS, period);
  const double seen_until = awake ? now : last_step_s_;
  last_step_s_ = now;
  if (motion_until_s_ < 0.0 || seen_until - motion_until_s_ <= 0.5 * period) return false;
  move(seen_until - motion_until_s_);
  motion_until_s_ = seen_until;
  last_motion_s_ = seen_until;
  publish();
  return true;
}

bool SimDrive::free_run(double now) {
  const double period = cycle_s();
  if (!(period > 0.0)) return false;
  if (state == PowerState::operation_enabled && csp()) return hold_through_late_sync(now, period);
  last_step_s_ = now;
  motion_until_s_ = -1.0;  // the drive's time starts again at the next SYNC in CSP
  if (now - last_motion_s_ < kFreeRunAfterPeriods * period) return false;
  const bool moving = energised() || velocity_m_s() != 0.0;
  if (!moving) {
    last_motion_s_ = now;
    return false;
  }
  while (now - last_motion_s_ >= period) {
    move(period);
    last_motion_s_ += period;
  }
  publish();
  return true;
}

void SimDrive::on_sync(std::vector<can::Frame>& out) {
  const double gap_s = now_s() - motion_until_s_;
  if (lone_sync_ && state == PowerState::operation_enabled && csp() && motion_until_s_ >= 0.0 &&
      gap_s > 0.5 * cycle_s() && gap_s < kMaxHeldGapS) {
    // Overdue, and nothing else waited: the master was late as well (set_lone_sync), and the
    // drive held its last target through the gap before this SYNC samples it.
    move(gap_s);
    motion_until_s_ = last_motion_s_ = now_s();
    publish();  // the objects the TPDOs below map
  }
  // Synchronous TPDOs sample the state at SYNC.
  sync_tpdos_.clear();
  emit_sync_tpdos(sync_tpdos_);
  const double now = now_s();
  if (now < drop_until_s) sync_tpdos_.clear();
  // Delayed frames keep their order; when the delay ends, whatever waits goes out first.
  const bool delaying = now < delay_until_s;
  while (!delayed.empty() && (!delaying || delayed.front().first <= now)) {
    out.push_back(delayed.front().second);
    delayed.pop_front();
  }
  if (delaying) {
    for (const can::Frame& f : sync_tpdos_)
      delayed.emplace_back(now + detail::kFrameDelayS, f);
  } else {
    out.insert(out.end(), sync_tpdos_.begin(), sync_tpdos_.end());
  }
  // Synchronous RPDO data (controlword, target) takes effect at SYNC.
  take_sync_rpdos(out);
  const double period = cycle_s();
  // The drive's time: one period a SYNC, from the first (or the first after a long gap).
  if (motion_until_s_ < now - kFreeRunAfterPeriods * period) motion_until_s_ = now;
  move(period);
  motion_until_s_ += period;
  last_motion_s_ = now;
  publish();
}

std::array<std::uint8_t, 5> SimDrive::on_master_lost() {
  using canopen::AbortConnectionOption;
  const auto option = static_cast<AbortConnectionOption>(
      od().get<std::int16_t>({canopen::kIndexAbortConnectionOption, 0}));
  const bool enabled = state == PowerState::operation_enabled;
  const bool powered = state == PowerState::ready_to_switch_on || state == PowerState::switched_on;
  switch (option) {
    case AbortConnectionOption::quick_stop:
      if (enabled) {
        state = PowerState::quick_stop_active;
        begin_quick_stop("quick stop (0x6007 = 3)");
      } else if (powered) {
        state = PowerState::switch_on_disabled;
        report("switch on disabled (0x6007 = 3, it was not moving)");
      }
      break;
    case AbortConnectionOption::disable_voltage:
      if (enabled || powered || state == PowerState::quick_stop_active) {
        state = PowerState::switch_on_disabled;
        servo_.hold();
        report("switch on disabled (0x6007 = 2)");
      }
      break;
    case AbortConnectionOption::fault:
      od().set<std::uint16_t>({kIndexErrorCode, 0}, canopen::emcy_code::kHeartbeatError);
      if (enabled || state == PowerState::quick_stop_active) {
        state = PowerState::fault_reaction_active;
        quick_stop_since_s_ = now_s();
        ramping_ = true;
        slow_down_ = false;
        report("fault reaction: stops along its ramp, then fault (0x6007 = 1)");
      } else if (powered) {
        state = PowerState::fault;
        report("fault (0x6007 = 1)");
      }
      break;
    default:
      report("no reaction (0x6007 = 0): keeps following its last target");
      break;
  }
  publish();
  const auto sw = od().get<std::uint16_t>({canopen::kIndexStatusword, 0});
  // The EMCY's manufacturer bytes carry the statusword after the reaction: with the master
  // gone there is no SYNC and so no TPDO to show it.
  return {static_cast<std::uint8_t>(sw), static_cast<std::uint8_t>(sw >> 8), 0, 0, 0};
}

bool SimDrive::csp() const {
  return od().get<std::int8_t>({kIndexModeDisplay, 0}) == canopen::kModeCyclicSynchronousPosition;
}

std::int16_t SimDrive::quick_stop_option() const {
  return od().get<std::int16_t>({canopen::kIndexQuickStopOption, 0});
}

double SimDrive::stop_decel_m_s2(bool slow_down) const {
  return od().get<std::uint32_t>({slow_down ? kIndexProfileDecel : kIndexQuickStopDecel, 0}) /
         units_.increments_per_m;
}

std::int32_t SimDrive::actual_increments() const noexcept {
  const std::int32_t n = increments(servo_.position_m() + encoder_offset_m);
  const bool reversed = (od().get<std::uint8_t>({kIndexPolarity, 0}) & kPositionPolarity) != 0;
  return reversed ? -n : n;
}

double SimDrive::target_m() {
  const auto target = od().get<std::int32_t>({canopen::kIndexTargetPosition, 0});
  const auto low = od().get<std::int32_t>({kIndexSoftwareLimits, 1});
  const auto high = od().get<std::int32_t>({kIndexSoftwareLimits, 2});
  const std::int32_t limited = std::clamp(target, std::min(low, high), std::max(low, high));
  limited_ = limited != target;
  const bool reversed = (od().get<std::uint8_t>({kIndexPolarity, 0}) & kPositionPolarity) != 0;
  // The drive closes its loop on its own encoder, so an encoder jump moves the mechanism.
  return metres(reversed ? -limited : limited) - encoder_offset_m;
}

void SimDrive::begin_quick_stop(const char* why) {
  quick_stop_since_s_ = now_s();
  const std::int16_t option = quick_stop_option();
  if (option == static_cast<std::int16_t>(canopen::QuickStopOption::disable)) {
    state = PowerState::switch_on_disabled;
    servo_.hold();
    report(std::string(why) + ": switch on disabled at once (0x605A = 0)");
    return;
  }
  ramping_ = true;
  slow_down_ = option == 1 || option == 5;
  char text[112];
  std::snprintf(text, sizeof text,
                ": ramping down at %.2f m/s^2 from %.1f mm/s (0x605A = %d, 0x%04X)",
                stop_decel_m_s2(slow_down_), std::abs(velocity_m_s()) * 1e3, option,
                slow_down_ ? kIndexProfileDecel : kIndexQuickStopDecel);
  report(why + std::string(text));
}

void SimDrive::move(double dt) {
  if (state == PowerState::operation_enabled && homing()) return move_homing(dt);
  if (state == PowerState::operation_enabled && csp()) {
    // A leg pushing out with load_n is compressed by it: f = k·(target − x).
    const double deflection_m = stiffness_n_per_m > 0.0 ? load_n / stiffness_n_per_m : 0.0;
    double drift_m = 0.0;
    if (wrong_setpoint_since_s >= 0.0) {
      const double t = now_s() - wrong_setpoint_since_s;
      drift_m = 0.5 * kWrongSetpointAccelMS2 * t * t;
    }
    servo_.step(target_m() - deflection_m + drift_m, dt);
    return;
  }
  limited_ = false;
  const bool stopping =
      state == PowerState::quick_stop_active || state == PowerState::fault_reaction_active;
  if (!stopping || !ramping_) {
    servo_.hold();
    return;
  }
  if (!servo_.stop(stop_decel_m_s2(slow_down_), dt)) return;
  ramping_ = false;
  const std::string after =
      " after " + std::to_string(std::lround((now_s() - quick_stop_since_s_) * 1e3)) + " ms";
  if (state == PowerState::fault_reaction_active) {
    state = PowerState::fault;
    report("at rest" + after + ": fault");
  } else if (holds_in_quick_stop()) {
    report("at rest" + after +
           ": holds in quick stop active (0x605A = " + std::to_string(quick_stop_option()) + ")");
  } else {
    state = PowerState::switch_on_disabled;
    report("at rest" + after + ": switch on disabled");
  }
}

bool SimDrive::holds_in_quick_stop() const {
  const std::int16_t option = quick_stop_option();
  return option >= 5 && option <= 8;
}

void SimDrive::publish() {
  auto sw = canopen::statusword_of(state);
  // CSP: bit 12 "drive follows the command value" while enabled; bit 11 while 0x607D limits.
  if (state == PowerState::operation_enabled && csp()) sw |= kStatusFollowsCommand;
  if (state == PowerState::operation_enabled && homing()) sw |= homing_status();
  if (limited_) sw |= kStatusInternalLimit;
  od().set<std::uint16_t>({canopen::kIndexStatusword, 0}, sw);
  od().set<std::int32_t>({canopen::kIndexPositionActual, 0}, actual_increments());
  const double per_s = servo_.velocity_m_s() * units_.velocity_increments_per_m_s * mounting_;
  const bool reversed = (od().get<std::uint8_t>({kIndexPolarity, 0}) & kVelocityPolarity) != 0;
  od().set<std::int32_t>({canopen::kIndexVelocityActual, 0},
                         static_cast<std::int32_t>(std::lround(reversed ? -per_s : per_s)));
  set_force(force_n);
}

}  // namespace ankle::sim
