// One simulated CiA 402 servo drive with its load cell (private to the simulator, sim_drive.cpp):
// the power state machine driven by the controlword whether it comes by SDO or by RPDO, cyclic
// synchronous position and homing (mode 6: limit switches, index pulse, current position;
// sim_drive_homing.cpp), quick stop and the reaction to a lost master,
// the objects a CSP drive has (ankle-sim-drive.eds; docs/can.md, "The simulated nodes") with the
// value checks the EDS cannot say, the servo model, and the load-cell faults the fault injector
// sets.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "ankle/canopen/bus_description.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/sim/homing_sensors.hpp"
#include "ankle/sim/servo_model.hpp"
#include "ankle/sim/sim_node.hpp"
#include "sim_homing.hpp"

namespace ankle::sim {

namespace detail {
// frame-delay holds a drive's TPDOs back this long (a congested or faulty bus), for 100 ms.
constexpr double kFrameDelayS = 0.025;
}  // namespace detail

class SimDrive final : public SimNode {
 public:
  /// `units`: the drive's increments per metre and per m/s, and which way they count
  /// (every position, velocity and acceleration object is in them). `sensors`: its limit
  /// switches and index pulse; `absolute_encoder`: whether it may home on its current position
  /// (35/37; an incremental one refuses those methods at 0x6098).
  SimDrive(std::uint8_t id, const ServoParameters& servo, double quick_stop_decel_m_s2,
           const core::StrokeLimits& stroke, const canopen::DriveUnits& units = {},
           const HomingSensors& sensors = {}, bool absolute_encoder = true);

  canopen::PowerState state = canopen::PowerState::not_ready_to_switch_on;
  double force_n = 0.0;  ///< what the load cell reports
  double encoder_offset_m = 0.0;
  /// Sets encoder_offset_m and the position actual with it (an encoder at power-on).
  void set_encoder_offset(double m) {
    encoder_offset_m = m;
    publish();
  }
  /// The switches' state (fault injection: broken switches never come on).
  HomingSensors sensors;
  [[nodiscard]] bool absolute_encoder() const noexcept { return absolute_encoder_; }
  /// The axial force the leg holds (true, without the cell's noise and faults), N, and its
  /// position loop's stiffness, N/m (0: rigid): the servo settles load_n/stiffness short of
  /// its target.
  double load_n = 0.0;
  double stiffness_n_per_m = 0.0;
  // Load-cell faults.
  double spike_until_s = -1.0;
  bool stuck = false;
  double stuck_n = 0.0;
  double noise_sigma_n = 0.0;
  /// The wrong-setpoint fault: since when the drive follows a drifting target (< 0: never).
  double wrong_setpoint_since_s = -1.0;
  double drop_until_s = -1.0, delay_until_s = -1.0;
  std::deque<std::pair<double, can::Frame>> delayed;  ///< (due time, frame)

  [[nodiscard]] double position_m() const noexcept { return servo_.position_m(); }
  [[nodiscard]] double velocity_m_s() const noexcept { return servo_.velocity_m_s(); }
  /// The drive's interpolation period (0x60C2): the time one SYNC's target takes.
  [[nodiscard]] double cycle_s() const;

  /// A fault of its own (e.g. over-current): fault state, EMCY, 0x603F.
  void fault(std::vector<can::Frame>& out, std::uint16_t code);
  /// The load cell's reading at this SYNC, as the TPDO that follows will carry it.
  void set_force(double n);
  /// The drive's own effort at this SYNC (torque actual 0x6077, kEffortNewtonPerUnit a ‰): the
  /// leg's load `leg_load_n` through the screw's friction, kFrictionN, static (a play: standing,
  /// the screw does not turn until the load changed by more) or sliding (against the motion);
  /// 0 while the motor is not powered (not enabled, quick-stopping or reacting to a fault).
  void set_effort(double leg_load_n);
  static constexpr double kFrictionN = 5.0;
  static constexpr double kEffortNewtonPerUnit = 1.0;
  double effort_n = 0.0;
  void reboot(std::vector<can::Frame>& out);
  /// The drive's own loop runs on its own clock: when no SYNC has come for a while (its
  /// master is gone or stalled), it keeps following its last target, or goes on with its
  /// quick stop ramp, by itself. In CSP a SYNC overdue by more than half a period is a late
  /// cycle of the master: the drive holds its last target through it in real time, as a real
  /// drive's position loop does (and the supervisor's runaway model expects: docs/safety.md),
  /// for as long as the simulator was awake to see no SYNC come (its own thread kept off the
  /// CPU is no late master: the SYNCs that waited move one period each). Returns whether it
  /// moved.
  bool free_run(double now);
  /// Whether the SYNC handled next is the only one its batch of waiting frames holds
  /// (SimRunner): one that comes overdue after the simulator's own thread stood still was
  /// not waiting for it, so the master was late too (the whole machine stopped), and the
  /// drive held its target through the gap in real time, as a real drive does.
  void set_lone_sync(bool lone) noexcept { lone_sync_ = lone; }

 protected:
  void add_objects() override;
  void on_sync(std::vector<can::Frame>& out) override;
  [[nodiscard]] std::error_code check_download(ObjectAddress a,
                                               std::span<const std::uint8_t> data) override;
  void on_written(ObjectAddress a, std::vector<can::Frame>& out) override;
  std::array<std::uint8_t, 5> on_master_lost() override;

 private:
  static constexpr double kFreeRunAfterPeriods = 10.0;
  /// The simulator counts as awake between two of its steps this far apart at most (its
  /// thread waits 1 ms for a frame): an overdue SYNC it saw not come.
  static constexpr double kAwakeGapS = 0.0015;
  /// A lone overdue SYNC is held through up to this (beyond it the master's own watch and the
  /// nodes' heartbeat consumer have long reacted; the drive's time starts again).
  static constexpr double kMaxHeldGapS = 0.5;

  /// In CSP: holds the last target from motion_until_s_ until the simulator last saw no SYNC
  /// come (free_run). True if it moved.
  bool hold_through_late_sync(double now, double period);

  /// The power state machine takes the controlword in 0x6040 (CiA 402 §6).
  void apply_controlword(std::vector<can::Frame>& out);
  /// 0x6060 written: the mode (0x6061) follows at once, if the drive has it.
  void apply_mode();
  /// 0x60C2 from 0x1006, until the master sets 0x60C2 itself.
  void derive_interpolation_period();
  [[nodiscard]] bool csp() const;
  /// The motor carries current: enabled, quick-stopping or reacting to a fault.
  [[nodiscard]] bool energised() const noexcept {
    return state == canopen::PowerState::operation_enabled ||
           state == canopen::PowerState::quick_stop_active ||
           state == canopen::PowerState::fault_reaction_active;
  }
  [[nodiscard]] bool homing() const;  ///< mode 6 displayed
  /// Bit 4's rising edge in mode 6: homes on the current position (35/37) or starts the
  /// search of 17/18 and 1/2 (sim_homing.hpp) at 0x6099's speeds and 0x609A's acceleration.
  void start_homing();
  /// One step of the search in mode 6; home found sets the encoder to read 0x607C there.
  void move_homing(double dt);
  /// Statusword bits 10, 12 and 13 in mode 6 (CiA 402 §6.4).
  [[nodiscard]] std::uint16_t homing_status() const;
  [[nodiscard]] std::int16_t quick_stop_option() const;
  /// The deceleration of a stop (m/s²): 0x6084 for the slow-down ramp, else 0x6085.
  [[nodiscard]] double stop_decel_m_s2(bool slow_down) const;
  [[nodiscard]] std::int32_t actual_increments() const noexcept;
  /// Metres (or m/s, m/s²) to the drive's increments, and back; `mounting_` carries the sign.
  [[nodiscard]] std::int32_t increments(double m) const noexcept;
  [[nodiscard]] double metres(double increments) const noexcept;
  /// The target the servo follows (m), within the software position limits (0x607D).
  [[nodiscard]] double target_m();
  void begin_quick_stop(const char* why);
  /// One step of the drive's own loop: CSP following, or the stop ramp until at rest.
  void move(double dt);
  /// 0x605A 5..8: the drive stays in quick stop active once at rest.
  [[nodiscard]] bool holds_in_quick_stop() const;
  void publish();

  ServoModel servo_;
  double default_decel_m_s2_;
  core::StrokeLimits stroke_;
  canopen::DriveUnits units_;
  double mounting_ = 1.0;  ///< −1: a positive increment shortens the leg
  std::uint16_t previous_controlword_ = 0;
  std::uint16_t previous_homing_cw_ = 0;  ///< for the rising edge of bit 4 (homing start)
  bool homed_ = false;                    ///< homed since the last enable (statusword bit 12)
  bool absolute_encoder_ = true;
  HomingSearch search_;
  double last_motion_s_ = 0.0;
  /// In CSP, the drive's own time: the motion has been simulated up to here (one period a
  /// SYNC, and the holds through late ones); < 0 until the first SYNC.
  double motion_until_s_ = -1.0;
  double last_step_s_ = -1.0;  ///< the simulator's previous step (free_run), for kAwakeGapS
  bool lone_sync_ = false;     ///< set_lone_sync()
  double quick_stop_since_s_ = 0.0;
  bool ramping_ = false;                   ///< a quick stop or fault reaction not yet at rest
  bool slow_down_ = false;                 ///< the stop under way uses 0x6084
  bool interpolation_period_set_ = false;  ///< 0x60C2 written since power-on
  bool limited_ = false;                   ///< the target was beyond 0x607D (statusword bit 11)
  std::vector<can::Frame> sync_tpdos_;
};

}  // namespace ankle::sim
