// The PDOs the master uses (docs/can.md, "PDOs"), made once from the bus description: one plan
// that the boot maps, reads back and enables, that send_cycle() fills and that the cyclic path
// decodes every received PDO by (its length checked against the mapped one). The PDOs of a node
// that are not in it are switched off at boot. Built at construction (it throws); the cyclic
// path only reads it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "ankle/canopen/bus_description.hpp"

namespace ankle::canopen::pdo {

/// A mapping entry as CiA 301 writes it: index << 16 | sub-index << 8 | length in bits.
[[nodiscard]] constexpr std::uint32_t entry(std::uint16_t index, std::uint8_t sub,
                                            std::uint8_t bits) noexcept {
  return static_cast<std::uint32_t>(index) << 16 | static_cast<std::uint32_t>(sub) << 8 | bits;
}

/// Bit 31 of a PDO's COB-ID entry (sub-index 1 of its communication record): not valid.
inline constexpr std::uint32_t kInvalid = 0x80000000U;
/// The predefined connection set's PDO records a node may have: RPDO1–4 at 0x1400–0x1403,
/// TPDO1–4 at 0x1800–0x1803 (their mappings 0x200 above).
inline constexpr std::uint16_t kRpdoComm = 0x1400, kTpdoComm = 0x1800, kRecordsPerKind = 4;
inline constexpr std::uint16_t kMappingOffset = 0x200;
inline constexpr std::size_t kMaxEntries = 8;

/// What a mapped object is to the master.
enum class Field : std::uint8_t {
  controlword,
  target,
  statusword,
  position,
  velocity,
  force,
  effort,
  outputs,
  inputs
};

struct Mapped {
  std::uint32_t entry = 0;
  Field field = Field::statusword;
  std::uint8_t leg = 0;  ///< the drive (0..2) the value belongs to
  bool is_signed = true;
  [[nodiscard]] constexpr std::uint8_t bits() const noexcept { return entry & 0xFF; }
};

struct Spec {
  std::uint16_t comm_index = 0;  ///< 0x1400 + n (RPDO n+1) or 0x1800 + n (TPDO n+1)
  std::uint32_t cob_id = 0;      ///< CiA 301's predefined connection set for the node
  std::array<Mapped, kMaxEntries> mapped{};
  std::uint8_t count = 0;
  /// The frame's length: the mapped bits in bytes.
  [[nodiscard]] constexpr std::uint8_t bytes() const noexcept {
    unsigned bits = 0;
    for (std::size_t i = 0; i < count; ++i)
      bits += mapped[i].bits();
    return static_cast<std::uint8_t>((bits + 7) / 8);
  }
  [[nodiscard]] constexpr bool transmit() const noexcept { return comm_index >= kTpdoComm; }
  /// 1 for RPDO1/TPDO1 …
  [[nodiscard]] constexpr int number() const noexcept { return (comm_index & 0x1FF) + 1; }
};

enum class NodeKind : std::uint8_t { drive, io, force };

/// One node as the master boots and cycles it. Slots: the legs' drives 0..2, the I/O node 3,
/// the measuring node 4.
struct NodePlan {
  std::uint8_t node = 0;
  NodeKind kind = NodeKind::drive;
  int slot = 0;
  ExpectedIdentity identity;
  std::uint16_t device_profile = 0;  ///< the low word of 0x1000
  std::array<Spec, std::size_t{2} * kRecordsPerKind> pdos{};
  std::uint8_t pdo_count = 0;
  [[nodiscard]] std::span<const Spec> used() const noexcept { return {pdos.data(), pdo_count}; }
};

inline constexpr int kSlotCount = kLegCount + 2;

struct Plan {
  std::array<NodePlan, kSlotCount> nodes{};
  std::uint8_t node_count = 0;
  [[nodiscard]] std::span<const NodePlan> used() const noexcept {
    return {nodes.data(), node_count};
  }
  /// The node plan of a slot; nullptr for a slot the description has not (the measuring node).
  [[nodiscard]] const NodePlan* slot(int s) const noexcept {
    for (const NodePlan& n : used())
      if (n.slot == s) return &n;
    return nullptr;
  }
};

/// The plan of a description (validate() first): throws BusDescriptionError for a PDO that
/// does not fit in 8 bytes.
[[nodiscard]] Plan make_plan(const BusDescription& description);

}  // namespace ankle::canopen::pdo
