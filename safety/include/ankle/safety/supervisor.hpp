// The independent safety supervisor (docs/safety.md). It sees the raw measurements of every control
// cycle, decides on its own whether a hazard is present, and says what the loop must do in
// that same cycle: quick stop, release the buckle, reverse to neutral, pause. Faults latch;
// reset is refused while any latched hazard is still present. Each event records time, kind,
// measured value, limit and action. check() is noexcept and allocation-free.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>

#include "ankle/core/geometry.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"

namespace ankle::safety {

enum class Hazard : std::uint8_t {
  force_over_limit,
  force_fluctuation,
  load_reversal,
  rom_exceeded,
  stroke_exceeded,
  speed_exceeded,
  acceleration_exceeded,
  tracking_error,
  drive_fault,
  emcy,
  heartbeat_loss,
  node_reboot,
  bus_off,
  stop_button,
  strap_opened,
  deadman,
  restart,           ///< the daemon (re)started: drives stay disabled until reset and re-homed
  feedback_timeout,  ///< a drive's TPDO1 missed for longer than the limit (frames dropped/late)
  load_cell_stuck,   ///< a load cell reads the same value while its leg moves
  estop,             ///< the emergency stop of the API (therapist)
  /// A node reports it lost the master's heartbeat (EMCY 0x8130, or still in its error
  /// register and history at start-up): the master died, stalled or was cut off, and the
  /// node has protected itself (docs/can.md).
  master_loss,
  /// A node's heartbeat says it left operational by itself: it ignores the master's PDOs
  /// (drive commands, the buckle) until it is started again.
  node_not_operational,
  can_error,  ///< the CAN transport fails (interface down or gone, transmit queue full)
  /// Forward kinematics of the drives' actual positions failed: no pose fits the legs'
  /// lengths (a wrong position reading, or a broken mechanism), so the measured angle and
  /// speed that the ROM and speed checks watch are unknown.
  pose_unknown,
  /// In a range-of-motion assessment, the torque the legs hold against the patient went past
  /// the assessment's bound (its threshold plus a margin): the motion did not stop at the
  /// threshold, or the patient tensed.
  torque_over_limit,
  /// A leg's load cell stopped reporting, or never did (no TPDO2 of its mapped length for
  /// SafetyLimits::force_missing_s since the drive first answered): the force supervision of that
  /// leg would be blind. Nothing is enabled, or reset, until every leg reports again.
  force_missing,
  /// A PDO arrived with another length than its mapping: its data were not used (value: the
  /// bytes received, limit: the bytes mapped; the event's cob_id names node and PDO).
  pdo_length,
  /// In an active program: the foot accelerates beyond what the program commands (through the
  /// runaway filter, for kRunawayCycles cycles): a drive or the patient moves it, not the plan.
  runaway,
  /// In an active program: the torque on an axis rose faster than ActiveBounds::spasm_rate_nm_s
  /// (a spasm or a jerk, not a voluntary push).
  spasm,
  /// In an active program: the foot went past the program's virtual walls (its range plus
  /// ActiveBounds::wall_margin_rad, inside the patient's limits).
  virtual_wall,
  /// CiA 402 homing (docs/safety.md, "Homing"): a drive reported statusword bit 13 (homing
  /// error). The event's leg is the leg, its value the homing method, its limit the node.
  homing_error,
  /// Homing not done within HomingBounds::timeout_s of its start (value: the time taken).
  homing_timeout,
  /// While homing: the leg homing faster than its homing speed (with the servo's margin), or
  /// another leg moving at all (faster than kHomingRestMS): one leg at a time, slowly.
  homing_speed,
  /// While homing: a leg travelled further since homing began than its whole stroke allows.
  homing_travel,
  /// While homing the strap closed: homing is for an empty device (no patient).
  homing_strap_closed,
};
inline constexpr std::size_t kHazardCount = 35;
/// force_missing latches once a leg's force is missing this many consecutive cycles at the
/// least (6 ms at 500 Hz, 30 ms at 100 Hz): one or two late answers pass, a load cell that went
/// quiet does not. SafetyLimits::force_missing_s can only lengthen it.
inline constexpr std::uint32_t kForceMissingCycles = 3;
/// load_cell_stuck by the drive's effort: consecutive cycles beyond SafetyLimits::stuck_effort_n
/// (a single spike of the drive's current measurement is none).
inline constexpr int kStuckEffortCycles = 5;
[[nodiscard]] std::string_view to_string(Hazard h) noexcept;

/// What the loop must do; stronger actions include the weaker ones' stop.
enum class Action : std::uint8_t {
  none,
  pause,                      ///< decelerate within T_1 and hold (dead-man)
  reverse_to_neutral,         ///< load reversal: back to neutral, then pause
  quick_stop,                 ///< all drives quick stop; latched fault
  quick_stop_release_buckle,  ///< and the buckle released; latched fault
};
[[nodiscard]] std::string_view to_string(Action a) noexcept;

/// What the supervisor bounds in an active program (docs/safety.md, "Active programs"), set by
/// the engine from the program loaded. They replace the passive reactions that a patient's
/// effort triggers by design (load reversal, the force-rate limit).
struct ActiveBounds {
  int axis = 0;  ///< the program's axis
  /// The program's fastest plus a margin for the servo's tracking (kActiveSpeedMargin),
  /// never above the device's speed limit.
  double speed_rad_s = 0.0;
  /// The patient's torque bound on every axis; the device's own at the pose (its legs' force
  /// limit through the Jacobian, device_torque_limit_nm) bounds it further.
  double torque_nm = 0.0;
  /// The program's range on its axis (the furthest it commands each way, magnitudes); the
  /// walls are this plus wall_margin_rad, and never beyond the patient's limits.
  double positive_rad = 0.0, negative_rad = 0.0;
  double wall_margin_rad = 0.03490658503988659;  ///< 2°
  /// The fastest rise of the torque on an axis that is not a spasm: 300 N·m/s (a voluntary
  /// maximal contraction rises at 100–250 N·m/s at the ankle).
  double spasm_rate_nm_s = 300.0;
};

/// The speed margin of ActiveBounds::speed_rad_s over the program's fastest: 1.5 ×.
inline constexpr double kActiveSpeedMargin = 1.5;
/// Runaway: the measured angular acceleration (the drives' velocity through the Jacobian,
/// differenced, through a first-order low-pass of kRunawayFilterHz) beyond the commanded, both
/// as vectors over the three pose axes, by more than kRunawayAccelRadS2 (the difference's
/// Euclidean norm) for kRunawayCycles consecutive cycles. The commanded speed goes through the
/// servo's own response first (second order, kRunawayServoHz and kRunawayServoDamping: the
/// drives' position loop with the strap and foot, as the simulator models it, docs/can.md; a
/// real device's are identified and set here) and then the same low-pass: an admittance's
/// commanded acceleration turns from −45 to +45 °/s² within 30 ms and the foot rings after it,
/// so a 20 ms lag as the model stopped assist-as-needed as a runaway with no fault at all. Every
/// axis, not only the program's: one leg's drive running away turns the foot about all three,
/// and watched on the program's axis alone it was no runaway at all (isokinetic, sim
/// wrong-setpoint: stopped only by the speed or tracking bound, 150-220 ms later). A late cycle
/// is what the drives saw: their last target held until it came (the commanded speed zero
/// beyond one period), so the foot braking and catching up after a host stall is expected, not
/// a runaway (a 30 ms stall mid-stroke stopped an isokinetic session as one before).
inline constexpr double kRunawayFilterHz = 10.0;
inline constexpr double kRunawayAccelRadS2 = 1.5707963267948966;  ///< 90 °/s²
inline constexpr int kRunawayCycles = 5;
inline constexpr double kRunawayServoHz = 3.0;
inline constexpr double kRunawayServoDamping = 0.15;
/// The torque's rise rate for the spasm check, through a first-order low-pass of this cut-off
/// (the load cells' noise differenced is large).
inline constexpr double kSpasmFilterHz = 20.0;

/// The largest torque on pose axis `axis` the legs can hold at the Jacobian `jacobian` with no
/// leg above `force_limit_n`: F / max_i |(J⁻ᵀ e_axis)_i|. The device's torque limit per axis.
[[nodiscard]] double device_torque_limit_nm(const core::Mat3& jacobian, int axis,
                                            double force_limit_n) noexcept;

/// What holds instead of ROM supervision while the legs home (docs/safety.md, "Homing"), set by
/// the engine from the bus description when homing starts.
struct HomingBounds {
  int leg = 0;  ///< the leg homing now; the others must stay at rest
  std::array<std::uint8_t, 3> node{};
  std::array<std::int8_t, 3> method{};
  std::array<double, 3> speed_m_s{};  ///< each leg's fastest homing speed (switch or zero)
  double travel_m = 0.0;              ///< the most a leg may travel (distance) since homing began
  double timeout_s = 0.0;             ///< the whole homing's, from its start
};
/// The homing leg's speed bound: its homing speed × kHomingSpeedFactor + kHomingSpeedSlackMS
/// (the servo overshoots a speed step by half at 3 Hz and damping 0.15). The other legs are at
/// rest below kHomingRestMS.
inline constexpr double kHomingSpeedFactor = 1.6;
inline constexpr double kHomingSpeedSlackMS = 0.001;
inline constexpr double kHomingRestMS = 0.002;

/// Device limits (docs/safety.md defaults). A patient's limits may only lower them: narrowed_by().
struct SafetyLimits {
  double force_n = 300.0;
  double fluctuation_std_n = 30.0;
  double fluctuation_window_s = 0.050;
  double force_rate_n_s = 3000.0;
  double reversal_n = 200.0;
  double tracking_error_m = 0.003;
  double angular_speed_rad_s = 0.5235987755982988;   ///< 30 °/s
  double angular_accel_rad_s2 = 1.0471975511965976;  ///< 60 °/s²
  double deadman_s = 2.0;
  /// In an assessment (Measurements::assessing): the fastest the foot may move, and the
  /// largest torque the legs may hold against the patient on any axis. An assessment narrows
  /// the torque to its threshold plus a margin.
  /// 6 °/s: twice the fastest assessment, room for the servo's ringing at its 3 Hz after the
  /// stop at a threshold (the measured speed is the drives' own velocity, which host timing
  /// cannot inflate; docs/safety.md).
  double assessment_speed_rad_s = 0.10471975511965977;
  double assessment_torque_nm = 25.0;
  /// Feedback (TPDO1) missing for longer than this is a fault: dropped or delayed frames.
  double feedback_timeout_s = 0.010;
  /// A leg's load cell (TPDO2) missing for longer than kForceMissingCycles cycles and this long
  /// is force_missing: its force supervision is blind. 0 (the default): the cycles alone. A
  /// device property, not the patient's: a patient's limits leave it as it is.
  double force_missing_s = 0.0;
  /// A load cell whose reading does not change at all for this long while its leg moves at
  /// least stuck_motion_m is stuck: the force supervision would be blind.
  double stuck_window_s = 0.25;
  double stuck_motion_m = 0.002;
  /// Standing still (an isometric hold) the leg does not move: a reading that has not changed
  /// at all while its drive's own effort (Measurements::drive_effort_n) has moved further than
  /// this from its value at the reading's last change, for kStuckEffortCycles cycles, is stuck
  /// too. Above twice an actuator's static friction plus the effort's noise (docs/safety.md).
  double stuck_effort_n = 30.0;
  /// While homing (no patient on the device): the force on a leg, lower than force_n, so that
  /// a leg that meets an obstacle stops before it pushes hard.
  double homing_force_n = 100.0;
  /// The device's software ROM and actuator stroke (SPEC §2): their one owner. The config's
  /// [limits] fill them; the plan check, the supervisor, the API and the simulator's travel all
  /// read them from here. The prototype's measured mechanical range (SPEC §2, paper Table 3) is
  /// another datum: the physical end stops, which these lie inside.
  core::RomLimits rom = core::default_rom_limits();
  core::StrokeLimits stroke;

  /// The tighter of the two for every limit; a wider patient value is ignored.
  [[nodiscard]] SafetyLimits narrowed_by(const SafetyLimits& patient) const noexcept;
};

/// The CANopen nodes the supervisor watches by slot: the three drives, the I/O node and the
/// separate measuring node a bus description may have (canopen::Master's slots).
inline constexpr std::size_t kNodeSlots = 5;

/// Everything the supervisor looks at in one cycle, straight from the drives and the master.
struct Measurements {
  double t_s = 0.0;
  std::array<double, 3> force_n{};
  /// False while a leg has no load-cell reading yet (before its first TPDO2): its force checks
  /// wait, its fluctuation window starts with the first real reading, and the start-up latch
  /// (restart) cannot be reset.
  std::array<bool, 3> force_valid{true, true, true};
  /// Consecutive cycles without a fresh reading of each leg's load cell, counted from the
  /// drive's first answer (DriveFeedback::force_missed_cycles): force_missing once they span
  /// SafetyLimits::force_missing_s.
  std::array<std::uint32_t, 3> force_missed_cycles{};
  /// Each leg's axial force as its drive measures it on its own (torque actual 0x6077 through
  /// the bus description's N per ‰), N, positive = pushed; effort_known false where the drive
  /// has none mapped or sent none yet. The load cells' plausibility check (load_cell_stuck).
  std::array<double, 3> drive_effort_n{};
  std::array<bool, 3> effort_known{};
  /// A PDO of the wrong length is present (the master's PdoLengthFault): which frame, how long
  /// it was and should be, and the leg (−1 for the I/O node).
  bool pdo_length_fault = false;
  std::uint16_t pdo_length_cob_id = 0;
  std::uint8_t pdo_expected_bytes = 0, pdo_received_bytes = 0;
  std::int8_t pdo_length_leg = -1;
  core::Vec3 actual_displacement_m = core::Vec3::Zero();
  core::Vec3 commanded_displacement_m = core::Vec3::Zero();
  core::Vec3 commanded_leg_velocity_m_s = core::Vec3::Zero();  ///< the direction of motion
  core::Vec3 measured_pose = core::Vec3::Zero();
  /// False when forward kinematics failed this cycle: measured_pose and measured_rate_rad_s
  /// are then the last known ones, not the present.
  bool pose_known = true;
  core::Vec3 commanded_pose = core::Vec3::Zero();
  core::Vec3 measured_rate_rad_s = core::Vec3::Zero();
  core::Vec3 commanded_rate_rad_s = core::Vec3::Zero();
  core::Vec3 commanded_accel_rad_s2 = core::Vec3::Zero();
  bool in_motion = false;  ///< a plan is running: motion limits and tracking apply
  /// A range-of-motion assessment moves the foot: its speed and torque bounds apply.
  bool assessing = false;
  /// An active program runs: `active_bounds` apply instead of the load reversal and force-rate
  /// reactions.
  bool active = false;
  ActiveBounds active_bounds;
  /// The Jacobian at the measured pose (for the device's torque limit there).
  core::Mat3 jacobian = core::Mat3::Identity();
  /// The torque the legs' forces exert on (α, β, γ) at the measured pose (Jᵀ f), N·m.
  core::Vec3 torque_nm = core::Vec3::Zero();
  std::array<bool, 3> drive_fault{};
  std::array<bool, kNodeSlots> heartbeat_lost{};  ///< drives 1–3, I/O node, measuring node
  /// Consecutive SYNC cycles in which a drive sent no TPDO1 (0 while it answers every SYNC).
  std::array<std::uint32_t, 3> feedback_missed_cycles{};
  bool emcy = false;  ///< an EMCY arrived this cycle
  std::uint8_t emcy_node = 0;
  bool node_rebooted = false;  ///< a boot-up arrived this cycle
  std::uint8_t rebooted_node = 0;
  bool bus_off = false;    ///< the controller is bus-off now
  bool can_error = false;  ///< the CAN transport fails now (sends or receives return errors)
  int can_errno = 0;       ///< its error number (ENETDOWN, ENOBUFS, ...)
  /// A node reported this cycle that it lost the master's heartbeat (EMCY 0x8130), or was
  /// found so at start-up.
  bool master_lost = false;
  std::uint8_t master_lost_node = 0;
  /// Per node (drives 1–3, I/O node, the measuring node a bus description may have), whether
  /// its last heartbeat said operational; a slot the description has not stays true.
  std::array<bool, kNodeSlots> node_operational{true, true, true, true, true};
  std::array<std::uint8_t, kNodeSlots> node_ids{1, 2, 3, 10, 0};
  bool stop_pressed = false;
  bool strap_closed = true;
  /// False until the I/O node's first TPDO: the strap and stop inputs are then unknown, not
  /// "open" or "released". Unknown inputs raise no hazard, but the start-up latch (restart)
  /// cannot be reset until they are known, so nothing moves on inputs nobody has read.
  bool io_known = true;
  /// Every leg's length is known (every incremental encoder homed since power-on; always with
  /// absolute ones). Until then the ROM, stroke and pose checks, which would judge a pose made
  /// up from the encoders' power-on counts, wait, and so does the open-strap rule: nothing but
  /// homing may move the device, and homing wants it empty.
  bool pose_trusted = true;
  /// CiA 402 homing is under way: HomingBounds' rules hold instead of ROM supervision.
  bool homing = false;
  HomingBounds homing_bounds;
  /// Each drive's velocity actual (m/s): homing's speed and travel rules, which must not see
  /// the position actual jump when a leg finds home.
  core::Vec3 leg_velocity_m_s = core::Vec3::Zero();
  /// Statusword bit 13 (homing error) of each drive.
  std::array<bool, 3> homing_error{};
  /// The homing sequence gave up on HomingBounds::leg: its time-out passed (homing_timeout), or
  /// the drive refused the mode change or left operation enabled (homing_error).
  bool homing_timed_out = false;
  bool homing_refused = false;
  /// The device has been empty since homing began (the strap open throughout): an open strap
  /// is what it should be then, not a hazard, until it closes once (a patient strapped in).
  bool strap_open_expected = false;
  bool deadman_armed = false;  ///< a session moves and the dead-man watches it
  double last_keepalive_s = 0.0;
  bool estop = false;  ///< the API's emergency stop was pressed this cycle
};

/// What an event's value and limit measure (SI).
enum class Quantity : std::uint8_t {
  none,
  force_n,
  force_rate_n_s,
  length_m,
  angle_rad,
  speed_rad_s,
  accel_rad_s2,
  time_s,
  torque_nm,
  torque_rate_nm_s,
  node,       ///< a CANopen node id
  bytes,      ///< a frame's length
  speed_m_s,  ///< a leg's speed
};
[[nodiscard]] std::string_view unit_of(Quantity q) noexcept;  ///< SI symbol, "" for none/node
[[nodiscard]] Quantity quantity_of(Hazard h) noexcept;

/// What a check read at its trip besides its value and limit, so that a stop can be explained
/// (the daemon logs it with the event; docs/safety.md, "Why a stop happened"). NaN where the
/// check has none: the accelerations are the active programs' runaway check's only.
struct TripInputs {
  double cycle_s = std::numeric_limits<double>::quiet_NaN();  ///< since the cycle before
  /// The fastest measured and commanded speed over the pose axes, rad/s.
  double measured_rate_rad_s = std::numeric_limits<double>::quiet_NaN();
  double commanded_rate_rad_s = std::numeric_limits<double>::quiet_NaN();
  /// On the program's axis, through the runaway filter: the measured acceleration and the one
  /// the servo model expects for the commanded speed, rad/s².
  double measured_accel_rad_s2 = std::numeric_limits<double>::quiet_NaN();
  double expected_accel_rad_s2 = std::numeric_limits<double>::quiet_NaN();
  /// The largest leg force, N (the load that deflects the drives).
  double force_n = std::numeric_limits<double>::quiet_NaN();
};

struct SafetyEvent {
  double t_s = 0.0;
  Hazard kind = Hazard::restart;
  double value = 0.0;  ///< SI: N, N/s, m, rad, rad/s, rad/s², s, N·m; the node for CANopen events
  double limit = 0.0;
  Action action = Action::none;
  std::int8_t leg = -1;  ///< 0..2 where one leg revealed it
  Quantity quantity = Quantity::none;
  /// The CAN frame a CANopen event is about (pdo_length: node and PDO), 0 for none.
  std::uint16_t cob_id = 0;
  TripInputs inputs;
};

struct Verdict {
  Action action = Action::none;
  bool latched = false;  ///< a fault is latched: drives must stay stopped until reset
};

enum class ResetResult : std::uint8_t { ok, hazard_present, nothing_to_reset };

class Supervisor {
 public:
  /// Starts latched with Hazard::restart (docs/safety.md: after a daemon start the drives stay
  /// disabled until a person resets and re-homes). `cycle_s` sizes the fluctuation window.
  Supervisor(const SafetyLimits& limits, double cycle_s);

  [[nodiscard]] Verdict check(const Measurements& m) noexcept;
  /// Clears the latch when no latched hazard is present in `m`, or when the only one present
  /// is a ROM limit exceeded by at most kMaxRecoverableRad: then the way back to neutral is
  /// supervised (recovering()): the ROM bound is the pose at the reset plus a tolerance and
  /// only ever moves inwards, and the speed limit is kRecoverySpeedRadS, until the foot is
  /// back within the limits.
  [[nodiscard]] ResetResult reset(const Measurements& m) noexcept;
  [[nodiscard]] bool recovering() const noexcept { return recovering_; }

  static constexpr double kMaxRecoverableRad = core::deg_to_rad(5.0);
  static constexpr double kRecoveryToleranceRad = core::deg_to_rad(0.25);
  static constexpr double kRecoverySpeedRadS = core::deg_to_rad(12.0);

  [[nodiscard]] bool latched() const noexcept { return latched_mask_ != 0; }
  /// Bit i set: Hazard(i) is latched.
  [[nodiscard]] std::uint64_t latched_mask() const noexcept { return latched_mask_; }
  [[nodiscard]] bool is_latched(Hazard h) const noexcept {
    return (latched_mask_ >> static_cast<unsigned>(h)) & 1U;
  }
  /// The limits in force: the device's, narrowed by the patient's from now on (a session
  /// start). A patient can never widen a device limit.
  void apply_patient_limits(const SafetyLimits& patient) noexcept;
  [[nodiscard]] const SafetyLimits& limits() const noexcept { return limits_; }
  [[nodiscard]] const SafetyLimits& device_limits() const noexcept { return device_limits_; }
  /// Oldest first; false when none. The ring holds 128 events; more are counted as dropped.
  bool pop_event(SafetyEvent& e) noexcept;
  [[nodiscard]] std::uint64_t dropped_events() const noexcept { return dropped_; }

 private:
  static constexpr std::size_t kWindowCapacity = 256;
  struct ForceWindow {
    std::array<double, kWindowCapacity> samples{};
    std::size_t head = 0, count = 0;
    double sum = 0.0, sum_sq = 0.0;
    double last = 0.0;
    bool has_last = false;  ///< a reading last cycle (a missed one empties the window)
    [[nodiscard]] double std_n() const noexcept;
  };
  struct StuckWatch {
    double value = 0.0, since_t = 0.0, min_m = 0.0, max_m = 0.0;
    double effort_n = 0.0;  ///< the drive's effort when the reading last changed
    int effort_away_cycles = 0;
    bool has_value = false, has_effort = false;
    bool stuck = false;  ///< present until the reading changes
  };
  /// The load cell of `leg` stuck (load_cell_checks.cpp): its reading `f` unchanged while the
  /// leg moves, or while its drive's effort changes.
  void check_stuck(Verdict& v, const Measurements& m, int leg, double f) noexcept;
  /// `q`: what value and limit measure, where not quantity_of(h).
  void raise(Verdict& v, const Measurements& m, Hazard h, double value, double limit, Action a,
             int leg = -1, std::uint16_t cob_id = 0, Quantity q = Quantity::none) noexcept;
  /// The active programs' checks (active_checks.cpp).
  void check_active(Verdict& v, const Measurements& m) noexcept;
  /// Homing's rules (homing_checks.cpp).
  void check_homing(Verdict& v, const Measurements& m) noexcept;
  /// Whether the hazard's condition holds in these measurements (for reset).
  [[nodiscard]] bool present(Hazard h, const Measurements& m) const noexcept;
  /// Whether a leg's load-cell reading can be used this cycle (valid, not missing too long).
  [[nodiscard]] bool force_fresh(const Measurements& m, std::size_t leg) const noexcept;
  [[nodiscard]] bool any_force_blind(const Measurements& m) const noexcept;
  /// SafetyLimits::force_missing_s in cycles, at least kForceMissingCycles: worked out when the
  /// limits change (force_missing_cycles_), not in every cycle.
  [[nodiscard]] std::uint32_t compute_force_missing_cycles() const noexcept;

  SafetyLimits device_limits_;
  SafetyLimits limits_;
  bool recovering_ = false;
  core::RomLimits recovery_rom_{};
  std::size_t window_samples_;
  double cycle_s_;
  std::uint32_t force_missing_cycles_ = kForceMissingCycles;
  std::array<ForceWindow, 3> windows_{};
  std::array<StuckWatch, 3> stuck_{};
  struct ActiveWatch {
    bool has_last = false;
    /// Per pose axis: the measured speed last cycle and its derivative filtered; the speed
    /// and acceleration the servo's response to the commanded speed expects (expected_*), and
    /// the expected acceleration through the same filter.
    core::Vec3 rate_rad_s = core::Vec3::Zero();
    core::Vec3 accel_rad_s2 = core::Vec3::Zero();
    core::Vec3 expected_rate_rad_s = core::Vec3::Zero();
    core::Vec3 expected_accel_rad_s2 = core::Vec3::Zero();
    core::Vec3 commanded_accel_rad_s2 = core::Vec3::Zero();
    core::Vec3 torque_nm = core::Vec3::Zero();  ///< filtered
    int runaway_cycles = 0;
    /// The command the drives follow until the next cycle's samples (this cycle's).
    core::Vec3 sample_command_rad_s = core::Vec3::Zero();
  };
  ActiveWatch active_watch_;
  /// What this cycle's checks read, for the events they raise (SafetyEvent::inputs).
  TripInputs inputs_;
  double last_check_t_s_ = std::numeric_limits<double>::quiet_NaN();
  double last_cycle_s_ = std::numeric_limits<double>::quiet_NaN();
  /// How far apart this cycle's readings and the last cycle's were sampled, at least a period.
  /// Each cycle reads what the drives sampled at the previous cycle's SYNC (docs/can.md), so
  /// this is the last cycle's interval, not this one's: a stall's late cycle still reads what
  /// was sampled before it, and the next one what the drives did through the whole stall.
  /// Every rate of the readings (force, torque, acceleration) is taken over it.
  double sample_dt_s_ = 0.0;
  struct HomingWatch {
    bool on = false;
    double started_s = 0.0, last_t = 0.0;
    std::array<double, 3> travelled_m{};  ///< distance, from the drives' velocity actual
  };
  HomingWatch homing_watch_;
  std::uint64_t latched_mask_ = 0;
  std::uint64_t active_mask_ = 0;    ///< hazards present this cycle
  std::uint64_t previous_mask_ = 0;  ///< and last cycle: an event is logged at onset only
  static constexpr std::size_t kEventCapacity = 128;
  std::array<SafetyEvent, kEventCapacity> events_{};
  std::size_t event_head_ = 0, event_count_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace ankle::safety
