// Classic CAN frames (docs/can.md) and their SocketCAN `struct can_frame` wire layout, which the
// loopback transports carry byte for byte so that everything above them is unchanged.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace ankle::can {

inline constexpr std::uint32_t kStandardIdMask = 0x7FF;
inline constexpr std::uint32_t kExtendedIdMask = 0x1FFFFFFF;

struct Frame {
  std::uint32_t id = 0;   ///< 11-bit (standard) or 29-bit (extended) identifier, no flags
  bool extended = false;  ///< 29-bit identifier
  bool remote = false;    ///< remote transmission request
  bool error = false;     ///< SocketCAN error frame (id holds the CAN_ERR_* class bits)
  std::uint8_t dlc = 0;   ///< 0..8
  std::array<std::uint8_t, 8> data{};

  friend bool operator==(const Frame&, const Frame&) = default;
};

/// A standard data frame from bytes (at most 8 are used).
[[nodiscard]] Frame make_frame(std::uint32_t id, std::span<const std::uint8_t> bytes) noexcept;

/// Size of SocketCAN's `struct can_frame`: u32 can_id (flags in bits 31..29), u8 len, three
/// pad/reserved bytes, 8 data bytes. can_id is little-endian on the wire.
inline constexpr std::size_t kWireSize = 16;

void encode_wire(const Frame& frame, std::span<std::uint8_t, kWireSize> out) noexcept;

/// Decodes a wire frame; false (and `frame` untouched) when the bytes are not a valid classic
/// frame: wrong size, dlc > 8, an identifier beyond its format.
[[nodiscard]] bool decode_wire(std::span<const std::uint8_t> bytes, Frame& frame) noexcept;

}  // namespace ankle::can
