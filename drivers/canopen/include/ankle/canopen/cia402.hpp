// CiA 402 power state machine (docs/can.md): statusword decoding and controlword commands for the
// master, and the device-side transitions the simulated drives follow.
#pragma once

#include <cstdint>
#include <string_view>

namespace ankle::canopen {

inline constexpr std::uint16_t kIndexControlword = 0x6040, kIndexStatusword = 0x6041,
                               kIndexModesOfOperation = 0x6060, kIndexTargetPosition = 0x607A,
                               kIndexPositionActual = 0x6064, kIndexVelocityActual = 0x606C,
                               kIndexLoadCellForce = 0x2100;
/// 0x6077 torque actual value (i16, ‰ of the rated torque 0x6076): the drive's own effort.
inline constexpr std::uint16_t kIndexTorqueActual = 0x6077;
/// 0x6061 modes of operation display (i8), 0x6502 supported drive modes (u32, bit 7: CSP),
/// 0x60C2 interpolation time period (:01 u8 value, :02 i8 index: value × 10^index s).
inline constexpr std::uint16_t kIndexModesDisplay = 0x6061, kIndexSupportedDriveModes = 0x6502,
                               kIndexInterpolationPeriod = 0x60C2;
inline constexpr std::int8_t kModeCyclicSynchronousPosition = 8;
/// Homing (CiA 402 §6.4, docs/can.md): 0x6098 method (i8), 0x6099 speeds (:01 switch, :02 zero;
/// u32, velocity units), 0x609A acceleration (u32), 0x607C home offset (i32: what position
/// actual reads at home); mode 6.
inline constexpr std::uint16_t kIndexHomingMethod = 0x6098, kIndexHomingSpeeds = 0x6099,
                               kIndexHomingAcceleration = 0x609A, kIndexHomeOffset = 0x607C;
inline constexpr std::int8_t kModeHoming = 6;
/// Statusword in homing mode: bit 10 target reached, bit 12 homing attained, bit 13 error.
inline constexpr std::uint16_t kStatusTargetReached = 0x0400, kStatusHomingAttained = 0x1000,
                               kStatusHomingError = 0x2000;

/// What a drive does when its master is gone (0x1016 consumer time-out, bus-off): i16.
inline constexpr std::uint16_t kIndexAbortConnectionOption = 0x6007;
enum class AbortConnectionOption : std::int16_t {
  no_action = 0,
  fault = 1,            ///< fault reaction (stop), then fault
  disable_voltage = 2,  ///< switch on disabled at once
  quick_stop = 3,       ///< quick stop (0x605A), from operation enabled
};
/// How a quick stop ends: i16.
inline constexpr std::uint16_t kIndexQuickStopOption = 0x605A;
enum class QuickStopOption : std::int16_t {
  disable = 0,               ///< switch on disabled at once
  slow_down_ramp = 1,        ///< ramp, then switch on disabled
  quick_stop_ramp = 2,       ///< quick stop ramp, then switch on disabled (docs/can.md)
  slow_down_ramp_hold = 5,   ///< ramp, then stay in quick stop active
  quick_stop_ramp_hold = 6,  ///< quick stop ramp, then stay in quick stop active
};

namespace controlword {
inline constexpr std::uint16_t kShutdown = 0x06;
inline constexpr std::uint16_t kSwitchOn = 0x07;
inline constexpr std::uint16_t kEnableOperation = 0x0F;
inline constexpr std::uint16_t kDisableVoltage = 0x00;
inline constexpr std::uint16_t kQuickStop = 0x02;
inline constexpr std::uint16_t kFaultReset = 0x80;  ///< acts on the rising edge
}  // namespace controlword

enum class PowerState : std::uint8_t {
  not_ready_to_switch_on,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
};
[[nodiscard]] std::string_view to_string(PowerState s) noexcept;

/// The state a statusword reports (CiA 402 masks 0x4F / 0x6F).
[[nodiscard]] PowerState decode_statusword(std::uint16_t statusword) noexcept;
/// The state bits of a statusword (voltage-enabled and remote bits set as a drive does).
[[nodiscard]] std::uint16_t statusword_of(PowerState s) noexcept;

/// Device side: the state after a controlword, given the previous controlword (for the
/// fault-reset edge). A fault stays until reset and only then goes to switch-on-disabled.
[[nodiscard]] PowerState next_power_state(PowerState s, std::uint16_t controlword,
                                          std::uint16_t previous_controlword) noexcept;

/// Master side: the controlword that moves a drive one step toward operation enabled; in
/// fault it alternates 0 and fault_reset so that every second cycle is a rising edge.
[[nodiscard]] std::uint16_t controlword_towards_enabled(
    PowerState s, std::uint16_t previous_controlword) noexcept;

}  // namespace ankle::canopen
