// Little-endian integer packing, as CAN payloads, SocketCAN's can_id on the wire, SDO data
// and PDO objects all use it. One definition instead of a shift loop per call site.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace ankle::can {

/// Writes the low sizeof(T) bytes of `value` to `out`, least significant first.
template <typename T>
constexpr void put_le(std::uint8_t* out, T value) noexcept {
  static_assert(std::is_integral_v<T>);
  const auto bits = static_cast<std::make_unsigned_t<T>>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i)
    out[i] = static_cast<std::uint8_t>(bits >> (8 * i));
}

/// Reads sizeof(T) bytes, least significant first, as T (two's complement for signed T).
template <typename T>
constexpr T get_le(const std::uint8_t* in) noexcept {
  static_assert(std::is_integral_v<T>);
  std::make_unsigned_t<T> bits = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    bits = static_cast<std::make_unsigned_t<T>>(bits | static_cast<std::make_unsigned_t<T>>(in[i])
                                                           << (8 * i));
  return static_cast<T>(bits);
}

}  // namespace ankle::can
