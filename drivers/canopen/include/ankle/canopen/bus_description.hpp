// The bus description (docs/can.md, "Bringing up a drive from its EDS"): what the master needs to
// know of each node it boots and cycles, so that any CiA 402 drive can be a leg without a code
// change: its node id, EDS/DCF files, the identity it must report, its units and polarity, where
// each leg's force comes from (an object in the drive's own TPDO, or in a separate measuring
// node's), its homing and which PDOs carry what. SI units inside; the configuration file
// (server/config, `[[bus.node]]`) has them in millimetres. The default is the simulated device,
// exactly. validate() refuses a description as a whole, naming the node and the key, before
// anything is sent on the bus.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include "ankle/canopen/sdo.hpp"

namespace ankle::canopen {

inline constexpr int kLegCount = 3;

/// What a node of the description is for; the config file's `role`.
enum class NodeRole : std::uint8_t { leg1, leg2, leg3, strap_io, force };
[[nodiscard]] std::string_view to_string(NodeRole role) noexcept;

/// The identity (0x1018) a node must report at boot; a mismatch refuses it by name. An unset
/// vendor or product is not checked (a description written before the hardware is chosen).
struct ExpectedIdentity {
  std::optional<std::uint32_t> vendor_id, product_code;
  std::uint32_t revision_min = 0, revision_max = 0xFFFFFFFF;
};

/// The integer type of a PDO-mapped value.
enum class WireType : std::uint8_t { i16, i32 };
[[nodiscard]] constexpr std::uint8_t bits_of(WireType t) noexcept {
  return t == WireType::i16 ? 16 : 32;
}

/// A drive's units on the wire (CiA 402 user units): position and velocity increments per
/// metre, and which way an increment goes.
struct DriveUnits {
  double increments_per_m = 1e6;             ///< 0x6064/0x607A (1 µm)
  double velocity_increments_per_m_s = 1e6;  ///< 0x606C (1 µm/s)
  /// false: a positive increment lengthens the leg; true: it shortens it (a drive mounted the
  /// other way round, or its 0x607E polarity set).
  bool inverted = false;
};

/// Where a leg's force comes from: one object in a TPDO of the leg's drive or of a measuring
/// node (CiA 404-like), its type and scale. Positive = the leg pushed (compression).
struct ForceInput {
  std::uint8_t node = 0;  ///< 0: the leg's own drive
  std::uint8_t tpdo = 2;  ///< the TPDO number (1..4) of that node that carries it
  ObjectAddress object{0x2100, 0};
  WireType type = WireType::i16;
  double newton_per_unit = 0.1;
};

/// The drive's own measure of its effort (CiA 402 torque actual 0x6077, i16 in ‰ of the rated
/// torque 0x6076, or current actual 0x6078), which its current loop measures whatever the load
/// cell says: the supervisor's witness that a standing leg's load changed (docs/safety.md,
/// load_cell_stuck). Mapped after the velocity in the velocity TPDO. `newton_per_unit` is the
/// leg's axial force per unit through the screw (rated torque × 2π / lead × efficiency / 1000 for
/// 0x6077), positive = the leg pushed; the drive's polarity (DriveUnits::inverted) applies.
struct EffortInput {
  ObjectAddress object{0x6077, 0};  // kIndexTorqueActual
  WireType type = WireType::i16;
  double newton_per_unit = 1.0;
};

/// CiA 402 homing (0x6098 method, 0x6099 speeds, 0x609A acceleration, 0x607C offset).
struct HomingDescription {
  std::int8_t method = 37;  ///< 35/37 current position, 17/18 limit switch, 1/2 + index pulse
  double switch_speed_m_s = 0.005;  ///< searching for the switch
  double zero_speed_m_s = 0.001;    ///< searching for the zero (index pulse, switch edge)
  double acceleration_m_s2 = 0.05;
  double offset_m = 0.0;  ///< 0x607C: the position the home position reads
  double timeout_s = 30.0;
};

struct DriveDescription {
  std::uint8_t node = 0;
  std::string eds_file, dcf_file;  ///< as an integrator's tools find them; not read by the master
  ExpectedIdentity identity;
  DriveUnits units;
  /// An absolute encoder knows the leg's length at power-on: only such a drive may home on its
  /// current position (methods 35/37).
  bool absolute_encoder = true;
  ForceInput force;
  /// None: the drive's EDS has no effort to map; the boot says so and active programs, whose
  /// standing legs only the effort can vouch for, are refused (docs/safety.md).
  std::optional<EffortInput> effort;
  HomingDescription homing;
  /// PDO numbers (1..4): the RPDO with controlword and target, the TPDO with statusword and
  /// position actual, the TPDO with velocity actual.
  std::uint8_t rpdo = 1, tpdo_position = 1, tpdo_velocity = 2;
};

struct IoDescription {
  std::uint8_t node = 0;
  std::string eds_file, dcf_file;
  ExpectedIdentity identity;
  std::uint8_t rpdo = 1, tpdo = 1;  ///< buckle output 0x6200:01, inputs 0x6000:01
};

/// A node that measures the legs' forces on its own (CiA 404-like): its TPDOs carry the objects
/// the legs' ForceInput name.
struct ForceNodeDescription {
  std::uint8_t node = 0;
  std::string eds_file, dcf_file;
  ExpectedIdentity identity;
  /// The profile in the low word of 0x1000 (CiA 404: 0x0194).
  std::uint16_t device_profile = 0x0194;
};

struct BusDescription {
  std::array<DriveDescription, kLegCount> legs;
  IoDescription strap_io;
  std::optional<ForceNodeDescription> force_node;

  /// The simulated device (ankle-sim, the daemon's built-in device) as it is: nodes 1, 2, 3
  /// and 10, 1 µm and 1 µm/s, positive = longer, the load cell 0x2100 (i16, 0.1 N) in TPDO2,
  /// with velocity actual and torque actual 0x6077 (i16, 1 N of leg force per ‰),
  /// identity vendor 0x00A4C1E0, product 0x192/0x191, revision 1.x, homing method 37.
  [[nodiscard]] static BusDescription simulated();
};

/// The legs whose drive reports no effort of its own (no EffortInput), "leg2,leg3", or "" when
/// every drive does: the supervisor cannot see a load cell frozen while such a leg stands still
/// (docs/safety.md), so active programs are refused on it and the boot says so.
[[nodiscard]] std::string legs_without_effort(const BusDescription& description);

/// A description that cannot be used: `role` and `key` name what is wrong ("leg2",
/// "force.index"), what() says why.
class BusDescriptionError : public std::invalid_argument {
 public:
  BusDescriptionError(NodeRole role, std::string key, const std::string& why);
  [[nodiscard]] NodeRole role() const noexcept { return role_; }
  [[nodiscard]] const std::string& key() const noexcept { return key_; }
  /// what() without the role and key it begins with.
  [[nodiscard]] const std::string& why() const noexcept { return why_; }

 private:
  NodeRole role_;
  std::string key_, why_;
};

/// Throws BusDescriptionError for the first problem: a node id outside 1..127 or used twice, a
/// PDO number outside 1..4, a PDO over 8 bytes, units that are not positive and finite, a force
/// on a node the description does not have (or the measuring node without a leg using it), an
/// object the master maps itself, a homing method the master does not have or one on the
/// current position for an incremental encoder, speeds, acceleration or time-out not positive,
/// a revision range the wrong way round.
void validate(const BusDescription& description);

}  // namespace ankle::canopen
