#include "ankle/canopen/services.hpp"

#include <algorithm>

namespace ankle::canopen {

std::string_view to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::boot_up:
      return "boot_up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::pre_operational:
      return "pre_operational";
  }
  return "unknown";
}

can::Frame nmt_frame(NmtCommand command, std::uint8_t node) noexcept {
  can::Frame f;
  f.id = kNmtId;
  f.dlc = 2;
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

can::Frame sync_frame() noexcept {
  can::Frame f;
  f.id = kSyncId;
  return f;
}

can::Frame heartbeat_frame(std::uint8_t node, NmtState state) noexcept {
  can::Frame f;
  f.id = kHeartbeatBase + node;
  f.dlc = 1;
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

can::Frame emcy_frame(std::uint8_t node, const Emcy& emcy) noexcept {
  can::Frame f;
  f.id = kEmcyBase + node;
  f.dlc = 8;
  f.data[0] = static_cast<std::uint8_t>(emcy.error_code);
  f.data[1] = static_cast<std::uint8_t>(emcy.error_code >> 8);
  f.data[2] = emcy.error_register;
  std::copy(emcy.manufacturer.begin(), emcy.manufacturer.end(), f.data.begin() + 3);
  return f;
}

std::optional<Emcy> decode_emcy(const can::Frame& f) noexcept {
  if (f.extended || f.remote || f.error || f.id <= kEmcyBase || f.id > kEmcyBase + 0x7F ||
      f.dlc != 8)
    return std::nullopt;
  Emcy e;
  e.error_code = static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8);
  e.error_register = f.data[2];
  std::copy_n(f.data.begin() + 3, 5, e.manufacturer.begin());
  return e;
}

}  // namespace ankle::canopen
