// Ways a simulated node may depart from CiA 301/402 or from what the master asks of it, so that
// the master's boot and run-time checks (docs/can.md, "What the master checks") can be tested
// against a drive that is wrong in exactly one way. A default NodeQuirks is a conforming node.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

namespace ankle::sim {

struct NodeQuirks {
  std::uint8_t node = 0;  ///< the node these apply to (a drive 1..3 or the I/O node)
  /// 0x1000 reads this instead of the node's own device type (e.g. 0x00000191 on a drive).
  std::optional<std::uint32_t> device_type;
  /// 0x6502 (supported drive modes) reads this instead (e.g. without bit 7: no CSP).
  std::optional<std::uint32_t> supported_drive_modes;
  /// 0x6060 = 8 is accepted but the drive stays in its previous mode: 0x6061 keeps reading 0.
  bool ignores_mode = false;
  /// TPDO2 goes out with this many data bytes whatever is mapped (0: as mapped).
  std::uint8_t tpdo2_bytes = 0;
  /// TPDO2 is never sent, though it is mapped and valid.
  bool no_tpdo2 = false;
  /// TPDO2 stops being sent from this device time on (seconds since power-on; < 0: never).
  double tpdo2_stops_at_s = -1.0;
  /// The TPDO2 mapping reads back with its first entry's sub-index changed, while the frames
  /// still go out as the node really maps them (a firmware that reports wrongly).
  bool tpdo2_mapping_reads_back_different = false;
  /// Objects the node does not have at all: every access aborts 0x06020000 (e.g. 0x1016,
  /// 0x6007, 0x1029, 0x60C2).
  std::vector<std::uint16_t> missing_objects;
};

/// The identity a simulated node reports (0x1018:01–03) when it is to be another product than
/// its EDS says (sim::describe, from a bus description).
struct SimIdentity {
  std::uint8_t node = 0;
  std::uint32_t vendor_id = 0, product_code = 0, revision = 0;
};

}  // namespace ankle::sim
