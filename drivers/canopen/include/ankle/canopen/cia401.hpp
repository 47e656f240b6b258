// CiA 401 generic I/O objects the strap/stop node uses (docs/can.md): 8-bit digital inputs and
// outputs, and the outputs' error mode and error value, which say what an output does on a
// communication error (its master gone): keep its value, or take the error value.
#pragma once

#include <cstdint>

namespace ankle::canopen {

inline constexpr std::uint16_t kIndexDigitalInputs = 0x6000;      ///< :01 u8
inline constexpr std::uint16_t kIndexDigitalOutputs = 0x6200;     ///< :01 u8
inline constexpr std::uint16_t kIndexErrorModeOutputs = 0x6206;   ///< :01 u8, 1 bit per output
inline constexpr std::uint16_t kIndexErrorValueOutputs = 0x6207;  ///< :01 u8, 1 bit per output

namespace io_bit {
inline constexpr std::uint8_t kBuckle = 0x01;       ///< output: the buckle magnet powered
inline constexpr std::uint8_t kStrapClosed = 0x01;  ///< input
inline constexpr std::uint8_t kStopPressed = 0x02;  ///< input
}  // namespace io_bit

}  // namespace ankle::canopen
