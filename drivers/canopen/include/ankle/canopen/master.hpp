// CANopen master for the ankle robot (docs/can.md): boots three CiA 402 drives and the CiA 401
// strap/stop I/O node as CiA 302 does it, every check before any drive may move (errors left
// from before, NMT, device type and identity, supported drive modes, heartbeat producer, the
// PDOs it does not use switched off, its own PDOs mapped and read back, CSP mode confirmed,
// each node's watch on the master's heartbeat and its reaction to losing it, start; the table
// in docs/can.md, "What the master checks"), then runs the cyclic exchange: RPDOs and SYNC out,
// TPDOs in (each checked against its mapped length), the master's own heartbeat out, heartbeat
// consumer, EMCY and bus-state events. boot() is configuration code and throws; everything
// cyclic is noexcept and allocation-free.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "ankle/can/transport.hpp"
#include "ankle/canopen/bus_description.hpp"
#include "ankle/canopen/sdo_client.hpp"
#include "ankle/canopen/services.hpp"

namespace ankle::canopen {

inline constexpr int kDriveCount = kLegCount;

namespace pdo {
struct Plan;
}

struct MasterConfig {
  /// The nodes, their units, force inputs and PDOs (bus_description.hpp); validated by the
  /// Master's constructor.
  BusDescription bus = BusDescription::simulated();
  /// The SYNC rate, which is the control loop's (server/device's DeviceOptions::rate_hz, the
  /// loop rate's one owner). No default here: a Master refuses a config that leaves it unset.
  double cycle_hz = 0.0;
  std::uint16_t heartbeat_producer_ms = 100;
  double heartbeat_timeout_factor = 3.0;  ///< consumer time = factor × producer time
  std::chrono::milliseconds boot_timeout{2000};
  SdoClientOptions sdo;
  double bitrate_bps = 1e6;
  double max_bus_load = 0.8;
  /// The master's own node id and heartbeat period (docs/can.md). It is produced from poll(), so
  /// from the control loop's own thread: a stalled loop is a silent master. 0: none.
  std::uint8_t master_node = 0x7F;
  std::uint16_t master_heartbeat_ms = 50;
  /// Every node's consumer time for it (0x1016:01), after which the node protects itself.
  std::uint16_t master_heartbeat_consumer_ms = 150;
};

/// The frames the master consumes, as receive filters for its transport: EMCY, SDO response
/// and heartbeat of every node, and every TPDO it maps (error frames come anyway).
[[nodiscard]] std::vector<can::CanFilter> receive_filters(const MasterConfig& config);

/// Boot failed: which node, which step, which object (empty when no object is involved), why
/// and, when the node refused an SDO transfer (or never answered it), the abort code. The
/// node is refused: nothing on the bus is enabled.
class BootError : public std::runtime_error {
 public:
  BootError(std::uint8_t node, std::string step, std::string object, const std::string& why);
  /// An SDO transfer of `address` failed with `ec` (an SDO abort code or a transport error);
  /// `protects` says what the object is for, so the refusal says what would be missing.
  BootError(std::uint8_t node, std::string step, ObjectAddress address, std::error_code ec,
            std::string_view protects = {});
  [[nodiscard]] std::uint8_t node() const noexcept { return node_; }
  [[nodiscard]] const std::string& step() const noexcept { return step_; }
  [[nodiscard]] const std::string& object() const noexcept { return object_; }
  /// The object of a failed SDO transfer.
  [[nodiscard]] std::optional<ObjectAddress> address() const noexcept { return address_; }
  /// The CiA 301 abort code of a refused transfer (the node's, or the client's 0x05040000 on
  /// a time-out); 0 when the failure was not an SDO abort.
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  /// Why the node is refused: what() without the node, step and object it begins with.
  [[nodiscard]] const std::string& reason() const noexcept { return reason_; }
  /// What the missing or refused object protects against; empty where the step gave none.
  [[nodiscard]] const std::string& protects() const noexcept { return protects_; }

 private:
  std::uint8_t node_;
  std::string step_, object_, reason_, protects_;
  std::optional<ObjectAddress> address_;
  std::uint32_t abort_code_ = 0;
};

enum class EventKind : std::uint8_t {
  boot_up,         ///< a node sent boot-up outside boot(): it rebooted
  heartbeat_lost,  ///< no heartbeat within the consumer time
  heartbeat_restored,
  nmt_state,  ///< heartbeat reports a state other than operational
  emcy,
  bus_state,  ///< error frame: error passive, bus-off, restarted, ...
  /// Found at boot, before the node was reset: an error the node still has from before this
  /// master started (0x1001 non-zero; `emcy` holds the register and the newest entry of
  /// 0x1003, e.g. 0x8130 when it lost the previous master's heartbeat).
  logged_error,
  transport_error,     ///< sending or receiving failed (can::is_link_failure): the onset
  transport_restored,  ///< frames go out again after a transport_error
  /// A PDO arrived with another length than its mapping (`pdo`): its data were not used. One
  /// event at the onset; the feedback's PdoLengthFault stays until a frame of the right length.
  pdo_length,
};
[[nodiscard]] std::string_view to_string(EventKind k) noexcept;

struct MasterEvent {
  EventKind kind = EventKind::boot_up;
  std::uint8_t node = 0;
  double t_s = 0.0;
  Emcy emcy;                                        ///< for EventKind::emcy and logged_error
  NmtState nmt = NmtState::operational;             ///< for EventKind::nmt_state
  can::BusState bus = can::BusState::error_active;  ///< for EventKind::bus_state
  std::error_code error;                            ///< for EventKind::transport_error
  /// For EventKind::pdo_length: the frame's COB-ID, the mapped and the received length.
  std::uint16_t cob_id = 0;
  std::uint8_t expected_bytes = 0, received_bytes = 0;
};

/// A PDO of the wrong length (docs/can.md): present from the first such frame until one of the
/// mapped length arrives.
struct PdoLengthFault {
  bool active = false;
  std::uint16_t cob_id = 0;
  std::uint8_t expected_bytes = 0, received_bytes = 0;
};

/// A 32-bit object value as integrators read it: "0x00000192".
[[nodiscard]] std::string hex32(std::uint32_t value);

/// What a node said about itself at boot (0x1000, 0x1018, 0x1008–0x100A), for the log and
/// the API. The strings are empty where the node has no such object.
struct NodeIdentity {
  std::uint8_t node = 0;
  std::uint32_t device_type = 0;
  std::uint32_t vendor_id = 0, product_code = 0, revision = 0, serial_number = 0;
  std::string device_name, hardware_version, software_version;
  /// Drives: 0x6502, the modes it supports (bit 7: cyclic synchronous position).
  std::uint32_t supported_drive_modes = 0;
  bool interpolation_period_set = false;  ///< 0x60C2 was there and now holds the cycle
};

/// How the transport has fared: failed sends and receives (can::is_link_failure) since boot.
struct TransportHealth {
  std::uint64_t send_errors = 0, receive_errors = 0;
  std::error_code last_error;
  bool failing = false;  ///< the last cycle had a failure (cleared by a cycle without one)
};

/// SI per wire unit of one drive, precomputed from its description (DriveUnits, ForceInput):
/// the sign carries the polarity, so the cyclic path multiplies only.
struct WireScale {
  double m_per_increment = 1e-6;
  double m_s_per_increment = 1e-6;
  double newton_per_unit = 0.1;
  double newton_per_effort_unit = 0.0;  ///< 0: the drive has no effort mapped
};

/// A drive's feedback as its TPDOs carry it (the description's wire units), with SI accessors:
/// the layers above the master read metres and newtons only.
struct DriveFeedback {
  std::uint16_t statusword = 0;
  std::int32_t position_increments = 0;
  std::int32_t force_units = 0;  ///< the force object's value (WireScale::newton_per_unit)
  std::int32_t velocity_increments_s = 0;
  WireScale scale;
  [[nodiscard]] double position_m() const noexcept {
    return position_increments * scale.m_per_increment;
  }
  [[nodiscard]] double force_n() const noexcept { return force_units * scale.newton_per_unit; }
  /// The drive's own effort (EffortInput) as a leg force, N; known once a PDO carried it.
  std::int32_t effort_units = 0;
  std::uint64_t effort_count = 0;
  [[nodiscard]] double effort_n() const noexcept {
    return effort_units * scale.newton_per_effort_unit;
  }
  [[nodiscard]] double velocity_m_s() const noexcept {
    return velocity_increments_s * scale.m_s_per_increment;
  }
  /// PDOs received with the position (statusword, position actual) and with the force.
  std::uint64_t tpdo1_count = 0, force_count = 0;
  double last_tpdo1_s = 0.0;
  /// Consecutive SYNC cycles without a TPDO1 from this drive, counted once it has sent one:
  /// dropped or delayed frames (updated by the first poll() after each SYNC).
  std::uint32_t missed_cycles = 0;
  std::uint32_t tpdo1_since_sync = 0;
  /// Consecutive SYNC cycles without a TPDO2 (the load cell) of the mapped length, counted
  /// from the drive's first TPDO1 on, whether or not a TPDO2 ever came: a drive that answers
  /// but sends no force is counted as missing it from its first answer (docs/safety.md).
  std::uint32_t force_missed_cycles = 0;
  std::uint32_t force_since_sync = 0;
  PdoLengthFault pdo_length;
  /// Statuswords read by SDO while the drive is not operational (no TPDO then tells it).
  std::uint64_t sdo_status_count = 0;
};

/// One expedited SDO transfer the cyclic side asked of a drive (Master::request_download,
/// request_upload): at most one per drive at a time, its answer taken by handle().
struct CyclicSdo {
  enum class State : std::uint8_t { idle, pending, done, failed };
  State state = State::idle;
  ObjectAddress address;
  std::int32_t value = 0;        ///< written, or read (sign-extended from its length)
  std::uint32_t abort_code = 0;  ///< failed: the node's abort, or 0x05040000 on no answer
  double sent_s = 0.0;
};

struct IoFeedback {
  bool strap_closed = false;
  bool stop_pressed = false;
  std::uint64_t count = 0;
  PdoLengthFault pdo_length;
};

class Master {
 public:
  /// Throws BusDescriptionError for a description validate() refuses, can::BusLoadError when
  /// the PDO set's worst-case load exceeds max_bus_load.
  Master(can::Transport& bus, MasterConfig config);
  ~Master();
  Master(const Master&) = delete;
  Master& operator=(const Master&) = delete;

  /// Boots every node from power-on to NMT operational; throws BootError after sending NMT
  /// stop to all nodes (those booted before the refused one leave operational). The heartbeat
  /// consumer then counts from the steady clock's now (see restart_heartbeat_watch). The
  /// nodes watch the master's heartbeat from its first one on, i.e. from the first poll().
  void boot();
  /// Restarts every heartbeat deadline from `now_s`, for callers on another time base (a
  /// simulated clock).
  void restart_heartbeat_watch(double now_s) noexcept { last_heartbeat_s_.fill(now_s); }

  // --- cyclic: noexcept, no allocation ---
  /// Receives every pending frame, checks heartbeat deadlines, and sends the master's own
  /// heartbeat when it is due (every master_heartbeat_ms; after a stall, at once).
  void poll(double now_s) noexcept;
  void handle(const can::Frame& frame, double now_s) noexcept;
  /// The next RPDO of `drive`: controlword and target position in its wire units.
  void set_drive_command(int drive, std::uint16_t controlword,
                         std::int32_t target_increments) noexcept;
  /// The same with the target in metres (rounded to the drive's increment, saturated).
  void set_drive_target(int drive, std::uint16_t controlword, double target_m) noexcept;
  /// The same with the target latched to the drive's last reported position, exactly.
  void hold_drive(int drive, std::uint16_t controlword) noexcept;
  void set_buckle_powered(bool powered) noexcept { buckle_powered_ = powered; }
  /// The RPDO of every drive and of the I/O node, then SYNC.
  void send_cycle() noexcept;
  void send_nmt(NmtCommand command, std::uint8_t node) noexcept;
  /// Cyclic SDO (CiA 402 homing's mode changes, stepped by the control loop): sends one
  /// expedited download of `bytes` (1, 2 or 4) or an upload to `drive`; false while another of
  /// its transfers is pending. The answer (or kCyclicSdoTimeoutS without one) completes it.
  bool request_download(int drive, ObjectAddress a, std::int32_t value, std::uint8_t bytes,
                        double now_s) noexcept;
  bool request_upload(int drive, ObjectAddress a, double now_s) noexcept;
  [[nodiscard]] const CyclicSdo& cyclic_sdo(int drive) const noexcept {
    return cyclic_sdo_[static_cast<std::size_t>(drive)];
  }
  static constexpr double kCyclicSdoTimeoutS = 0.1;

  [[nodiscard]] const DriveFeedback& drive(int i) const noexcept {
    return drives_[static_cast<std::size_t>(i)];
  }
  [[nodiscard]] const IoFeedback& io() const noexcept { return io_; }
  /// Slots: the drives 0..2, the I/O node 3, the measuring node 4 (when the description has
  /// one; slot_count() says).
  [[nodiscard]] int slot_count() const noexcept { return slot_count_; }
  /// A node's NMT state as its last heartbeat reported it (slot as in slot_of).
  [[nodiscard]] NmtState nmt_state(int slot) const noexcept {
    return nmt_state_[static_cast<std::size_t>(slot)];
  }
  /// True once a node sent a boot-up after boot(): it lost its configuration (PDOs, its watch
  /// on the master) and only a new boot() may start it again.
  [[nodiscard]] bool needs_configuration(int slot) const noexcept {
    return rebooted_[static_cast<std::size_t>(slot)];
  }
  /// The node id of a slot (drives 0..2, the I/O node 3, the measuring node 4).
  [[nodiscard]] std::uint8_t node_of(int slot) const noexcept;
  /// What the node of a slot reported at boot (valid once boot() returned).
  [[nodiscard]] const NodeIdentity& identity(int slot) const noexcept {
    return identities_[static_cast<std::size_t>(slot)];
  }
  [[nodiscard]] std::uint64_t heartbeats_sent() const noexcept { return heartbeats_sent_; }
  [[nodiscard]] const MasterConfig& config() const noexcept { return config_; }
  /// Oldest event first; false when none. Events beyond the ring's capacity are counted.
  bool pop_event(MasterEvent& event) noexcept;
  [[nodiscard]] std::uint64_t dropped_events() const noexcept { return dropped_events_; }
  /// Counters that other threads (metrics) may read while the loop runs the master: the loop
  /// thread owns everything else here, these alone are atomic.
  [[nodiscard]] std::uint64_t frames_received() const noexcept {
    return frames_received_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t transport_errors() const noexcept {
    return transport_errors_.load(std::memory_order_relaxed);
  }
  /// The loop thread's view of the transport (not for other threads).
  [[nodiscard]] const TransportHealth& transport_health() const noexcept { return health_; }
  /// Index of a node: drives 0..2 in leg order, the I/O node 3, the measuring node 4; −1 for
  /// other nodes.
  [[nodiscard]] int slot_of(std::uint8_t node) const noexcept;
  /// Worst-case share of the bus the configured PDO set takes (checked at construction).
  [[nodiscard]] double bus_load() const noexcept { return bus_load_; }

 private:
  void boot_node(int slot);
  /// A TPDO's length against its mapping; false (and the fault noted) when it differs.
  bool check_length(const can::Frame& f, std::uint8_t expected, PdoLengthFault& fault,
                    double now_s) noexcept;
  /// A received PDO of the plan: its values into the feedback.
  void decode(const can::Frame& f, int slot, int pdo, double now_s) noexcept;
  /// Reads what a node still reports from before (0x1001, 0x1003:01); logged_error event.
  void survey(std::uint8_t node);
  void produce_heartbeat(double now_s) noexcept;
  /// Which drives answered the last SYNC (missed_cycles, force_missed_cycles).
  void count_answers() noexcept;
  /// A drive that is not operational sends no TPDO1: its statusword is read by expedited
  /// SDO instead (SDO works in pre-operational), one request per 100 ms, answered in handle().
  void poll_statusword(int drive, double now_s) noexcept;
  void push(const MasterEvent& e) noexcept;
  void note(std::error_code ec, bool sending) noexcept;
  int drive_index(std::uint8_t node) const noexcept;

  can::Transport& bus_;
  MasterConfig config_;
  std::unique_ptr<const pdo::Plan> plan_;
  int slot_count_ = 0;
  /// The TPDOs the master decodes: COB-ID, slot and index into that slot's PDOs.
  struct Rx {
    std::uint32_t cob_id = 0;
    int slot = 0, pdo = 0;
  };
  std::array<Rx, 16> rx_{};
  std::size_t rx_count_ = 0;
  bool booting_ = false;
  std::array<DriveFeedback, kDriveCount> drives_{};
  std::array<std::uint16_t, kDriveCount> controlwords_{};
  std::array<std::int32_t, kDriveCount> targets_{};
  static constexpr std::size_t kSlots = kDriveCount + 2;
  IoFeedback io_;
  bool buckle_powered_ = true;
  std::array<double, kSlots> last_heartbeat_s_{};
  std::array<bool, kSlots> heartbeat_lost_{};
  std::array<NmtState, kSlots> nmt_state_{};
  std::array<bool, kSlots> booted_{};
  std::array<bool, kSlots> rebooted_{};
  std::array<NodeIdentity, kSlots> identities_{};
  std::array<double, kDriveCount> next_status_poll_s_{};
  std::array<CyclicSdo, kDriveCount> cyclic_sdo_{};
  bool heartbeat_started_ = false;
  double next_heartbeat_s_ = 0.0;
  std::uint64_t heartbeats_sent_ = 0;
  static constexpr std::size_t kEventCapacity = 256;
  std::array<MasterEvent, kEventCapacity> events_{};
  std::size_t event_head_ = 0, event_count_ = 0;
  std::uint64_t dropped_events_ = 0;
  std::atomic<std::uint64_t> frames_received_{0}, transport_errors_{0};
  double bus_load_ = 0.0;
  TransportHealth health_;
  bool cycle_failed_ = false;  ///< a link failure since the last send_cycle()
  bool sync_sent_ = false;     ///< a SYNC went out since the last poll() counted its answers
  double last_poll_s_ = 0.0;
};

}  // namespace ankle::canopen
