// The simulated ankle robot (docs/can.md, docs/safety.md): three CiA 402 drives with servo models,
// the CiA 401 strap/stop I/O node, the mechanism (FK from the drives' positions), the patient's
// passive ankle and gravity seen by the load cells through the Jacobian, and injectable faults. It
// answers on the bus like hardware; time advances only through advance_to() and SYNC, so a
// run with the same seed and inputs is the same run.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/canopen/bus_description.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/sim/faults.hpp"
#include "ankle/sim/homing_sensors.hpp"
#include "ankle/sim/patient_effort.hpp"
#include "ankle/sim/quirks.hpp"
#include "ankle/sim/servo_model.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

/// The simulated patient's passive ankle. The resistance grows linearly in mid-range and then
/// steeply (exponentially) towards a per-direction end of range, as a real ankle's does: an
/// assessment finds that end where the resistance reaches its threshold.
struct PatientParameters {
  double stiffness_nm_rad = 8.0;  ///< passive stiffness in mid-range
  double damping_nms_rad = 0.5;
  double mass_kg = 4.0;  ///< foot and platform, at the virtual ankle centre
  /// The end of the passive range per direction: where the resistance reaches end_torque_nm,
  /// rising over the last few end_width_rad before it (e-fold per width).
  core::RomLimits end_of_range = default_end_of_range(core::default_rom_limits());
  double end_torque_nm = 10.0;
  double end_width_rad = 0.02617993877991494;  ///< 1.5°
  /// The voluntary effort per pose axis (patient_effort.hpp); none by default.
  std::array<EffortScript, 3> effort{};
  /// The relaxed lead-in at power-on and at each session's start, s (PatientEffort).
  double effort_rest_s = 0.0;

  /// A patient whose range ends 1° inside the device's ROM in every direction.
  static core::RomLimits default_end_of_range(const core::RomLimits& device_rom);
  /// The passive torque (N·m) the ankle exerts at angle `q` (rad) on a pose axis, whose range
  /// ends at `positive_end` and `negative_end` (magnitudes): it opposes q.
  [[nodiscard]] double passive_torque_nm(double q, double positive_end,
                                         double negative_end) const noexcept;
};

struct SimConfig {
  core::Geometry geometry = core::Geometry::paper_default();
  /// The simulated legs' travel from home, the device's physical end stops: the drives' own
  /// position limits (0x607D) and where its forward kinematics ends. A datum of the device, not
  /// the software stroke the supervisor enforces (safety::SafetyLimits::stroke); the daemon
  /// builds its simulated device to that stroke.
  core::StrokeLimits leg_travel;
  std::array<std::uint8_t, 3> drive_nodes{1, 2, 3};
  std::uint8_t io_node = 10;
  /// A separate load-cell node (ankle-sim-force.eds) with this id; 0: none, the drives' own
  /// load cells (0x2100) only. The drives' cells read on either way.
  std::uint8_t force_node = 0;
  /// Each drive's increments per metre and per m/s and which way it counts (default: 1 µm,
  /// 1 µm/s, positive = longer).
  std::array<canopen::DriveUnits, 3> drive_units{};
  /// Each leg's encoder: absolute (reads the leg's length from power-on, may home on its
  /// current position, 35/37) or incremental (reads it off by a random offset, drawn from the
  /// seed at each power-on, until homed on the switches; 0x6098 refuses 35/37).
  std::array<bool, 3> absolute_encoders{true, true, true};
  /// The largest offset an incremental encoder starts at, either way (m).
  double max_encoder_offset_m = 0.05;
  /// Each leg's limit switches and index pulse (homing_sensors.hpp).
  std::array<HomingSensors, 3> homing_sensors{};
  ServoParameters servo;
  PatientParameters patient;
  std::uint64_t seed = 1;
  double quick_stop_decel_m_s2 = 0.5;
  /// The load cells' own noise (standard deviation, N), as a real cell has: half of the 0.1 N
  /// the drives report in. Without it a smooth force can read the same for half a second while
  /// the leg moves 2 mm, which the supervisor rightly calls a stuck load cell.
  double load_cell_noise_n = 0.05;
  /// The largest axial force a leg holds against the patient's voluntary effort: what the
  /// patient asks for beyond it is not delivered (a patient stronger than the device), so the
  /// legs stay below the supervisor's 300 N force limit. The passive ankle and gravity are
  /// always delivered.
  double max_leg_force_n = 280.0;
  /// The drives' position-loop stiffness, N/mm: a leg holding force f sits f/k short of its
  /// target, so a push deflects the foot plate as on a real device. Unset: rigid (as before
  /// patients had effort) when no effort is scripted, kDefaultDriveStiffnessNPerMm otherwise.
  std::optional<double> drive_stiffness_n_per_mm;
  /// SDO downloads a node refuses (a node without that object), for the boot's refusal path.
  std::vector<RefusedWrite> refused_writes;
  /// Nodes that depart from the standard in one way each (quirks.hpp); none by default.
  std::vector<NodeQuirks> quirks;
  /// Nodes that report another identity than their EDS's (quirks.hpp); none by default.
  std::vector<SimIdentity> identities;
  /// Nodes (of drive_nodes and io_node) the device does not simulate, so that another CANopen
  /// stack can be that node on the same bus: they neither answer nor send. An absent drive's
  /// leg stands still at zero in the mechanism (the simulator cannot know where it is).
  std::vector<std::uint8_t> absent_nodes;
};

/// A CSP drive with a ball screw and its load cell: 0.5 mm at 200 N.
inline constexpr double kDefaultDriveStiffnessNPerMm = 400.0;

/// The stiffness a device of `config` has (SimConfig::drive_stiffness_n_per_mm resolved), N/mm.
[[nodiscard]] double drive_stiffness_n_per_mm(const SimConfig& config);

/// Makes the simulated device the one a bus description describes: its node ids, the identity
/// each node reports (where the description names vendor and product), each drive's units,
/// polarity and encoder kind (absolute or incremental), and the separate load-cell node when it has
/// one (its forces at 0x7130:01–03, i16, 0.1 N, as the simulator has them); describe(config,
/// canopen::BusDescription::simulated()) changes nothing. Throws std::invalid_argument for a
/// force input the simulator cannot give (another object, type or scale).
void describe(SimConfig& config, const canopen::BusDescription& bus);

class SimDrive;
class SimIoNode;
class SimForceNode;

/// How long `master-loss` keeps the master's frames from reaching the nodes.
inline constexpr double kMasterLossS = 1.0;

class SimDevice {
 public:
  explicit SimDevice(SimConfig config = {});
  ~SimDevice();

  /// Power-on of every node: boot-up messages.
  void power_on(std::vector<can::Frame>& out);
  /// One frame from the bus.
  void handle(const can::Frame& frame, std::vector<can::Frame>& out);
  /// Whether `frame` is a SYNC (on any node's 0x1005 COB-ID).
  [[nodiscard]] bool is_sync(const can::Frame& frame) const noexcept;
  /// Tells the drives whether the SYNC handled next is its batch's only one
  /// (SimDrive::set_lone_sync; SimRunner hands frames over in batches).
  void set_lone_sync(bool lone) noexcept;
  /// Advances device time: heartbeats, faults and time-outs due by then.
  void advance_to(double now_s, std::vector<can::Frame>& out);
  /// Sets the device's clock without running its timers, so frames handled next count as
  /// received now (a node's controller takes them in as they come, whatever its firmware is
  /// busy with); advance_to(now_s) follows.
  void set_clock(double now_s) noexcept;
  /// Schedules a fault at its time (device seconds since power-on).
  void inject(const FaultSpec& fault);
  /// Replaces the patient's effort scripts from now on (a test's patient who starts to push
  /// once the session is under way); validated (throws std::invalid_argument naming the field).
  /// The drives' stiffness stays as constructed.
  void set_patient_effort(const std::array<EffortScript, 3>& scripts, double rest_s = 0.0) {
    effort_ = PatientEffort(scripts, rest_s);
  }
  /// A session starts now: the patient's relaxed lead-in, if they have one (PatientEffort).
  void relax_patient() noexcept { effort_.relax_from(now_s_); }
  /// Gets every reaction of a node of its own (the master's heartbeat lost, a quick stop, the
  /// buckle released ...), in the device's thread.
  void set_reaction_sink(const ReactionSink& sink);

  // Observation, for tests and the simulator's own log.
  [[nodiscard]] double time_s() const noexcept { return now_s_; }
  /// The leg's true displacement from home (d = L − L_0): what the drive's position actual
  /// reads once homed, and from power-on with an absolute encoder.
  [[nodiscard]] double leg_displacement_m(int leg) const noexcept;
  /// How far the leg's encoder reads off its true displacement (m): the random power-on
  /// offset of an incremental encoder until it is homed, 0 for an absolute one.
  [[nodiscard]] double encoder_error_m(int leg) const noexcept;
  /// Breaks or mends a leg's limit switches (a broken switch never comes on).
  void set_switches_work(int leg, bool work) noexcept;
  /// An obstacle in a leg's way: from now its load cell sees a force rising at
  /// kObstacleRiseNPerS up to `force_n` (a leg pushing on something).
  void set_obstacle(int leg, double force_n) noexcept;
  static constexpr double kObstacleRiseNPerS = 100.0;
  /// The strap's sensor (a foot strapped in, or taken out).
  void set_strap_closed(bool closed) noexcept;
  [[nodiscard]] double leg_force_n(int leg) const noexcept {
    return forces_n_[static_cast<std::size_t>(leg)];
  }
  [[nodiscard]] const core::Pose& pose() const noexcept { return pose_; }
  /// The patient's voluntary torque delivered at the last mechanism update (what was asked
  /// for, within what the legs hold), N·m per pose axis.
  [[nodiscard]] const core::Vec3& patient_effort_nm() const noexcept { return effort_nm_; }
  /// The position-loop stiffness in force, N/mm (0: rigid).
  [[nodiscard]] double drive_stiffness_n_per_mm() const noexcept { return stiffness_n_per_mm_; }
  [[nodiscard]] canopen::PowerState drive_state(int leg) const noexcept;
  [[nodiscard]] bool buckle_powered() const noexcept;
  [[nodiscard]] std::uint64_t sync_count() const noexcept { return syncs_; }
  /// Nodes by slot: drives 0..2, the I/O node 3.
  [[nodiscard]] canopen::NmtState nmt_state(int slot) const noexcept;
  /// Whether the device simulates the node in `slot` (not one of SimConfig::absent_nodes).
  [[nodiscard]] bool simulates(int slot) const noexcept {
    return present_[static_cast<std::size_t>(slot)];
  }
  [[nodiscard]] std::uint8_t error_register(int slot) const noexcept;
  /// Whether every simulated node watches the master's heartbeat now (0x1016 set and armed).
  [[nodiscard]] bool watching_master() const noexcept;
  /// The node in `slot` (drives 0..2, the I/O node 3): its id and dictionary.
  [[nodiscard]] const SimNode& node(int slot) const noexcept {
    return *nodes()[static_cast<std::size_t>(slot)];
  }
  /// The separate load-cell node (SimConfig::force_node), nullptr without one.
  [[nodiscard]] const SimNode* force_node() const noexcept;

 private:
  [[nodiscard]] std::array<SimNode*, 4> nodes() const noexcept;
  void on_sync();
  void apply(const FaultSpec& f, std::vector<can::Frame>& out);
  void update_mechanism(double dt_s);
  /// An incremental encoder's random reading at power-on (drawn from the seed), reported.
  void draw_encoder_offset(std::size_t leg);

  SimConfig config_;
  core::Kinematics kinematics_;
  std::array<std::unique_ptr<SimDrive>, 3> drives_;
  std::unique_ptr<SimIoNode> io_;
  std::unique_ptr<SimForceNode> force_;
  std::array<bool, 4> present_{true, true, true, true};  ///< by slot
  std::vector<SimNode*> simulated_;                      ///< the nodes not absent, in slot order
  std::vector<FaultSpec> pending_;
  std::mt19937_64 rng_;
  std::mt19937_64 encoder_rng_;  ///< the encoders' power-on offsets, apart from the noise's
  double now_s_ = 0.0;
  std::uint64_t syncs_ = 0;
  core::Pose pose_ = core::Pose::Zero();
  core::Pose previous_pose_ = core::Pose::Zero();
  std::array<double, 3> forces_n_{};
  PatientEffort effort_;
  core::Vec3 effort_nm_ = core::Vec3::Zero();
  double stiffness_n_per_mm_ = 0.0;
  // Fault effects.
  double bus_off_until_s_ = -1.0;
  double master_cut_until_s_ = -1.0;
  std::vector<can::Frame> lost_, held_;  ///< sent while the bus was off; EMCYs kept for after
  double last_mechanism_s_ = 0.0;
  ReactionSink sink_;
  std::array<double, 3> obstacle_n_{};
  std::array<double, 3> obstacle_since_s_{};
  double spasm_since_s_ = -1.0;
  /// How much of the foot's load the platform carries: 1 strapped in, 0 with no foot in the
  /// device; it follows the strap over kFootRemovalS, as a foot is lifted out or set in, so
  /// that opening the strap is not a step in the legs' forces. Negative until the first step.
  double foot_share_ = -1.0;
  double spasm_direction_ = 0.0;
  int spasm_axis_ = 0;
};

}  // namespace ankle::sim
