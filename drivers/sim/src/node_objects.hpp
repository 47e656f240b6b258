// What the simulated nodes' sources share (private to the simulator): the COB-ID objects'
// indices and bits (CiA 301), and reading a value out of an SDO download's bytes.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <span>

namespace ankle::sim::detail {

inline constexpr std::uint16_t kIndexSyncCobId = 0x1005, kIndexEmcyCobId = 0x1014;
inline constexpr std::uint32_t kCobInvalid = 0x80000000U;   ///< bit 31: not valid / not used
inline constexpr std::uint32_t kCobExtended = 0x20000000U;  ///< bit 29: a 29-bit identifier

/// The little-endian value at the start of `data` (zero-extended when shorter).
template <typename T>
[[nodiscard]] T value_of(std::span<const std::uint8_t> data) {
  T v{};
  std::memcpy(&v, data.data(), std::min(sizeof(T), data.size()));
  return v;
}

[[nodiscard]] inline std::uint32_t u32(std::span<const std::uint8_t> data) {
  return value_of<std::uint32_t>(data);
}

}  // namespace ankle::sim::detail
