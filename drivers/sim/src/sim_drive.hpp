// One simulated CiA 402 servo drive with its load cell (private to sim_device.cpp): the
// power state machine, profile position with quick stop and the master's heartbeat watch,
// the servo model, and the load-cell faults the fault injector sets.
#pragma once

#include <linux/can/error.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "ankle/canopen/cia401.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/sim/servo_model.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

using canopen::PowerState;
using Access = ObjectDictionary::Access;
namespace error_register = canopen::error_register;

namespace detail {
constexpr std::uint32_t kDeviceTypeDrive = 0x00020192;  // CiA 402, servo
// frame-delay holds a drive's TPDOs back this long (a congested or faulty bus), for 100 ms.
constexpr double kFrameDelayS = 0.025;
}  // namespace detail

class SimDrive final : public SimNode {
 public:
  SimDrive(std::uint8_t id, const ServoParameters& servo, double quick_stop_decel)
      : SimNode(id, detail::kDeviceTypeDrive, "ankle-sim drive " + std::to_string(id)),
        servo_(servo),
        quick_stop_decel_(quick_stop_decel) {}

  PowerState state = PowerState::not_ready_to_switch_on;
  double force_n = 0.0;  ///< what the load cell reports
  double encoder_offset_m = 0.0;
  // Load-cell faults.
  double spike_until_s = -1.0;
  bool stuck = false;
  double stuck_n = 0.0;
  double noise_sigma_n = 0.0;
  double drop_until_s = -1.0, delay_until_s = -1.0;
  std::deque<std::pair<double, can::Frame>> delayed;  ///< (due time, frame)

  [[nodiscard]] double position_m() const noexcept { return servo_.position_m(); }
  [[nodiscard]] double velocity_m_s() const noexcept { return servo_.velocity_m_s(); }

  void fault(std::vector<can::Frame>& out, std::uint16_t code) {
    state = PowerState::fault;
    publish();
    raise_error(out, code, error_register::kGeneric | error_register::kCurrent, {id(), 0, 0, 0, 0});
  }

  /// The load cell's reading at this SYNC, as the TPDO that follows will carry it.
  void set_force(double n) {
    force_n = n;
    od().set<std::int16_t>(
        {canopen::kIndexLoadCellForce, 0},
        static_cast<std::int16_t>(std::clamp(std::lround(n * 10), -32768L, 32767L)));
  }

  void reboot(std::vector<can::Frame>& out) {
    const double x = servo_.position_m();
    power_on(out);
    servo_.reset(x);  // the mechanism stays where it is
  }

  /// The drive's own loop runs on its own clock: when no SYNC has come for a while (its
  /// master is gone or stalled), it keeps following its last target, or goes on with its
  /// quick stop ramp, by itself. Returns whether it moved.
  bool free_run(double now) {
    const double period = cycle_s();
    if (!(period > 0.0) || now - last_motion_s_ < kFreeRunAfterPeriods * period) return false;
    const bool moving = state == PowerState::operation_enabled ||
                        state == PowerState::quick_stop_active ||
                        state == PowerState::fault_reaction_active || velocity_m_s() != 0.0;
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

 protected:
  void add_objects() override {
    add_pdo_objects(1, 2);
    od().add_value<std::uint16_t>({canopen::kIndexControlword, 0}, Access::read_write, 0, true);
    od().add_value<std::uint16_t>({canopen::kIndexStatusword, 0}, Access::read_only, 0, true);
    od().add_value<std::int8_t>({canopen::kIndexModesOfOperation, 0}, Access::read_write, 0);
    od().add_value<std::int8_t>({0x6061, 0}, Access::read_only, 0);
    // Supported drive modes: cyclic synchronous position only (bit 7), the master's mode.
    od().add_value<std::uint32_t>({canopen::kIndexSupportedDriveModes, 0}, Access::read_only,
                                  1U << 7);
    od().add_value<std::int32_t>({canopen::kIndexTargetPosition, 0}, Access::read_write, 0, true);
    od().add_value<std::int32_t>({canopen::kIndexPositionActual, 0}, Access::read_only, 0, true);
    od().add_value<std::int32_t>({canopen::kIndexVelocityActual, 0}, Access::read_only, 0, true);
    od().add_value<std::int16_t>({canopen::kIndexLoadCellForce, 0}, Access::read_only, 0, true);
    // CiA 402 defaults: a lost master is a fault; a quick stop ramps to switch on disabled.
    od().add_value<std::int16_t>({canopen::kIndexAbortConnectionOption, 0}, Access::read_write,
                                 static_cast<std::int16_t>(canopen::AbortConnectionOption::fault));
    od().add_value<std::int16_t>(
        {canopen::kIndexQuickStopOption, 0}, Access::read_write,
        static_cast<std::int16_t>(canopen::QuickStopOption::quick_stop_ramp));
    state = PowerState::switch_on_disabled;
    previous_controlword_ = 0;
    publish();
  }

  void on_sync(std::vector<can::Frame>& out) override {
    // Synchronous TPDOs sample the state at SYNC.
    std::vector<can::Frame> tpdos;
    emit_tpdos(tpdos);
    const double now = now_s();
    if (now < drop_until_s) tpdos.clear();
    // Delayed frames keep their order; when the delay ends, whatever waits goes out first.
    const bool delaying = now < delay_until_s;
    while (!delayed.empty() && (!delaying || delayed.front().first <= now)) {
      out.push_back(delayed.front().second);
      delayed.pop_front();
    }
    if (delaying) {
      for (const can::Frame& f : tpdos)
        delayed.emplace_back(now + detail::kFrameDelayS, f);
    } else {
      out.insert(out.end(), tpdos.begin(), tpdos.end());
    }

    // Synchronous RPDO data takes effect at SYNC.
    const auto cw = od().get<std::uint16_t>({canopen::kIndexControlword, 0});
    const PowerState before = state;
    if (state != PowerState::fault_reaction_active)  // it ends by itself, at rest
      state = canopen::next_power_state(state, cw, previous_controlword_);
    previous_controlword_ = cw;
    if (before == PowerState::fault && state != PowerState::fault)
      clear_error(out, error_register::kGeneric | error_register::kCurrent);
    if (before == PowerState::operation_enabled && state == PowerState::quick_stop_active)
      begin_quick_stop("quick stop commanded");
    od().set<std::int8_t>({0x6061, 0}, od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}));
    if (state == PowerState::operation_enabled && before != PowerState::operation_enabled) {
      // Enable latches the target to the actual position: no jump.
      od().set<std::int32_t>({canopen::kIndexTargetPosition, 0}, actual_um());
    }
    move(cycle_s());
    last_motion_s_ = now;
    publish();
  }

  void on_sdo_download(ObjectAddress a) override {
    // A mode written by SDO is taken at once (CiA 402: 0x6061 shows it), SYNC or not.
    if (a == ObjectAddress{canopen::kIndexModesOfOperation, 0})
      od().set<std::int8_t>({canopen::kIndexModesDisplay, 0},
                            od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}));
  }

  std::array<std::uint8_t, 5> on_master_lost() override {
    using canopen::AbortConnectionOption;
    const auto option = static_cast<AbortConnectionOption>(
        od().get<std::int16_t>({canopen::kIndexAbortConnectionOption, 0}));
    const bool enabled = state == PowerState::operation_enabled;
    const bool powered =
        state == PowerState::ready_to_switch_on || state == PowerState::switched_on;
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
        if (enabled || state == PowerState::quick_stop_active) {
          state = PowerState::fault_reaction_active;
          quick_stop_since_s_ = now_s();
          ramping_ = true;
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

 private:
  static constexpr double kFreeRunAfterPeriods = 10.0;

  [[nodiscard]] double cycle_s() const { return od().get<std::uint32_t>({0x1006, 0}) * 1e-6; }
  [[nodiscard]] std::int16_t quick_stop_option() const {
    return od().get<std::int16_t>({canopen::kIndexQuickStopOption, 0});
  }
  [[nodiscard]] std::int32_t actual_um() const noexcept {
    return static_cast<std::int32_t>(std::lround((servo_.position_m() + encoder_offset_m) * 1e6));
  }
  void begin_quick_stop(const char* why) {
    quick_stop_since_s_ = now_s();
    const std::int16_t option = quick_stop_option();
    if (option == static_cast<std::int16_t>(canopen::QuickStopOption::disable)) {
      state = PowerState::switch_on_disabled;
      servo_.hold();
      report(std::string(why) + ": switch on disabled at once (0x605A = 0)");
      return;
    }
    ramping_ = true;
    char text[96];
    std::snprintf(text, sizeof text, ": ramping down at %.2f m/s^2 from %.1f mm/s (0x605A = %d)",
                  quick_stop_decel_, std::abs(velocity_m_s()) * 1e3, option);
    report(why + std::string(text));
  }
  /// One step of the drive's own loop: CSP following, or the stop ramp until at rest.
  void move(double dt) {
    const bool csp = od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}) ==
                     canopen::kModeCyclicSynchronousPosition;
    if (state == PowerState::operation_enabled && csp) {
      // The drive closes its loop on its own encoder, so an encoder jump moves the mechanism.
      servo_.step(
          od().get<std::int32_t>({canopen::kIndexTargetPosition, 0}) * 1e-6 - encoder_offset_m, dt);
      return;
    }
    const bool stopping =
        state == PowerState::quick_stop_active || state == PowerState::fault_reaction_active;
    if (!stopping || !ramping_) {
      servo_.hold();
      return;
    }
    if (!servo_.stop(quick_stop_decel_, dt)) return;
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
  /// 0x605A 5..8: the drive stays in quick stop active once at rest.
  [[nodiscard]] bool holds_in_quick_stop() const {
    const std::int16_t option = quick_stop_option();
    return option >= 5 && option <= 8;
  }
  void publish() {
    od().set<std::uint16_t>({canopen::kIndexStatusword, 0}, canopen::statusword_of(state));
    od().set<std::int32_t>({canopen::kIndexPositionActual, 0}, actual_um());
    od().set<std::int32_t>({canopen::kIndexVelocityActual, 0},
                           static_cast<std::int32_t>(std::lround(servo_.velocity_m_s() * 1e6)));
    set_force(force_n);
  }

  ServoModel servo_;
  double quick_stop_decel_;
  std::uint16_t previous_controlword_ = 0;
  double last_motion_s_ = 0.0;
  double quick_stop_since_s_ = 0.0;
  bool ramping_ = false;  ///< a quick stop or fault reaction not yet at rest
};

}  // namespace ankle::sim
