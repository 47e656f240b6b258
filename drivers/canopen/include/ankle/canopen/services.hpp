// CiA 301 NMT, SYNC, heartbeat and EMCY framing (docs/can.md): fixed identifiers and payloads, and
// the communication objects by which a node watches its master (heartbeat consumer, error
// behaviour, error register and history).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "ankle/can/frame.hpp"

namespace ankle::canopen {

inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kHeartbeatBase = 0x700;
inline constexpr std::uint32_t kTpdo1Base = 0x180, kRpdo1Base = 0x200, kTpdo2Base = 0x280;

inline constexpr std::uint16_t kIndexErrorRegister = 0x1001;      ///< u8, bits below
inline constexpr std::uint16_t kIndexErrorHistory = 0x1003;       ///< :00 count, :01 newest (u32)
inline constexpr std::uint16_t kIndexProducerHeartbeat = 0x1017;  ///< u16, ms
inline constexpr std::uint16_t kIndexConsumerHeartbeat = 0x1016;  ///< :01 u32, see below
inline constexpr std::uint16_t kIndexErrorBehaviour = 0x1029;     ///< :01 communication error, u8

/// 0x1016:0n: the node id to watch in bits 16..22 and its consumer time (ms) in bits 0..15;
/// a time of 0 (or node 0) disables the entry.
[[nodiscard]] constexpr std::uint32_t consumer_heartbeat_entry(std::uint8_t node,
                                                               std::uint16_t time_ms) noexcept {
  return static_cast<std::uint32_t>(node & 0x7F) << 16 | time_ms;
}

/// 0x1029:01 values: what a node does on a communication error (e.g. its master's heartbeat
/// lost).
enum class ErrorBehaviour : std::uint8_t {
  pre_operational = 0,  ///< change to pre-operational (if operational)
  no_change = 1,
  stopped = 2,
};

namespace error_register {
inline constexpr std::uint8_t kGeneric = 0x01;
inline constexpr std::uint8_t kCurrent = 0x02;
inline constexpr std::uint8_t kCommunication = 0x10;
}  // namespace error_register

namespace emcy_code {
inline constexpr std::uint16_t kErrorReset = 0x0000;      ///< "no error": a node's errors cleared
inline constexpr std::uint16_t kHeartbeatError = 0x8130;  ///< life guard or heartbeat error
inline constexpr std::uint16_t kOverCurrent = 0x2310;     ///< continuous over-current
}  // namespace emcy_code

enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  enter_pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};

enum class NmtState : std::uint8_t {
  boot_up = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
};
[[nodiscard]] std::string_view to_string(NmtState s) noexcept;

/// NMT command to one node, or to all with node 0.
[[nodiscard]] can::Frame nmt_frame(NmtCommand command, std::uint8_t node) noexcept;
[[nodiscard]] can::Frame sync_frame() noexcept;
/// Heartbeat (or boot-up, with NmtState::boot_up) of a node.
[[nodiscard]] can::Frame heartbeat_frame(std::uint8_t node, NmtState state) noexcept;

struct Emcy {
  std::uint16_t error_code = 0;     ///< e.g. 0x2310 over-current, 0x0000 error reset
  std::uint8_t error_register = 0;  ///< object 0x1001
  std::array<std::uint8_t, 5> manufacturer{};
};
[[nodiscard]] can::Frame emcy_frame(std::uint8_t node, const Emcy& emcy) noexcept;
/// The EMCY of a frame on 0x081..0x0FF with 8 bytes; nullopt otherwise.
[[nodiscard]] std::optional<Emcy> decode_emcy(const can::Frame& frame) noexcept;

}  // namespace ankle::canopen
