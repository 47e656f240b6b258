// The PDOs the master uses (docs/can.md, "PDOs"): one table that the boot maps, reads back and
// enables, and that the cyclic path checks every received PDO's length against. The PDOs of a
// node that are not in it are switched off at boot.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "ankle/canopen/cia401.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/services.hpp"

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

struct Spec {
  std::uint16_t comm_index = 0;  ///< 0x1400 + n (RPDO n+1) or 0x1800 + n (TPDO n+1)
  std::uint32_t cob_base = 0;    ///< + node id
  std::array<std::uint32_t, 2> entries{};
  std::uint8_t count = 0;
  [[nodiscard]] constexpr std::span<const std::uint32_t> mapped() const noexcept {
    return {entries.data(), count};
  }
  /// The frame's length: the mapped bits in bytes.
  [[nodiscard]] constexpr std::uint8_t bytes() const noexcept {
    unsigned bits = 0;
    for (std::size_t i = 0; i < count; ++i)
      bits += entries[i] & 0xFF;
    return static_cast<std::uint8_t>((bits + 7) / 8);
  }
  [[nodiscard]] constexpr bool transmit() const noexcept { return comm_index >= kTpdoComm; }
  /// 1 for RPDO1/TPDO1 …
  [[nodiscard]] constexpr int number() const noexcept { return (comm_index & 0x1FF) + 1; }
};

inline constexpr std::array<Spec, 3> kDrive = {{
    {kRpdoComm,
     kRpdo1Base,
     {entry(kIndexControlword, 0, 16), entry(kIndexTargetPosition, 0, 32)},
     2},
    {kTpdoComm,
     kTpdo1Base,
     {entry(kIndexStatusword, 0, 16), entry(kIndexPositionActual, 0, 32)},
     2},
    {kTpdoComm + 1,
     kTpdo2Base,
     {entry(kIndexLoadCellForce, 0, 16), entry(kIndexVelocityActual, 0, 32)},
     2},
}};
inline constexpr std::array<Spec, 2> kIo = {{
    {kRpdoComm, kRpdo1Base, {entry(kIndexDigitalOutputs, 1, 8)}, 1},
    {kTpdoComm, kTpdo1Base, {entry(kIndexDigitalInputs, 1, 8)}, 1},
}};

[[nodiscard]] constexpr std::span<const Spec> for_node(bool is_drive) noexcept {
  return is_drive ? std::span<const Spec>(kDrive) : std::span<const Spec>(kIo);
}

/// The length the master expects of a TPDO with this function code (0x180, 0x280 …) from a
/// drive or the I/O node; 0 when the master does not use that TPDO.
[[nodiscard]] constexpr std::uint8_t expected_bytes(bool is_drive,
                                                    std::uint32_t cob_base) noexcept {
  for (const Spec& s : for_node(is_drive))
    if (s.transmit() && s.cob_base == cob_base) return s.bytes();
  return 0;
}

}  // namespace ankle::canopen::pdo
