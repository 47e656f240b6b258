#include "ankle/can/frame.hpp"

#include <algorithm>

#include "ankle/can/little_endian.hpp"

namespace ankle::can {
namespace {
// SocketCAN flag bits of can_id (linux/can.h), spelled out so this file needs no kernel
// headers and behaves the same on every host.
constexpr std::uint32_t kEffFlag = 0x80000000U;
constexpr std::uint32_t kRtrFlag = 0x40000000U;
constexpr std::uint32_t kErrFlag = 0x20000000U;
}  // namespace

Frame make_frame(std::uint32_t id, std::span<const std::uint8_t> bytes) noexcept {
  Frame f;
  f.id = id & kStandardIdMask;
  f.dlc = static_cast<std::uint8_t>(std::min<std::size_t>(bytes.size(), 8));
  std::copy_n(bytes.begin(), f.dlc, f.data.begin());
  return f;
}

void encode_wire(const Frame& frame, std::span<std::uint8_t, kWireSize> out) noexcept {
  std::uint32_t id = frame.id & (frame.extended ? kExtendedIdMask : kStandardIdMask);
  if (frame.extended) id |= kEffFlag;
  if (frame.remote) id |= kRtrFlag;
  if (frame.error) id = (frame.id & kExtendedIdMask) | kErrFlag;
  put_le(out.data(), id);
  out[4] = std::min<std::uint8_t>(frame.dlc, 8);
  out[5] = out[6] = out[7] = 0;
  std::copy(frame.data.begin(), frame.data.end(), out.begin() + 8);
}

bool decode_wire(std::span<const std::uint8_t> bytes, Frame& frame) noexcept {
  if (bytes.size() != kWireSize) return false;
  const auto raw = get_le<std::uint32_t>(bytes.data());
  const std::uint8_t dlc = bytes[4];
  if (dlc > 8) return false;
  Frame f;
  f.error = (raw & kErrFlag) != 0;
  f.extended = !f.error && (raw & kEffFlag) != 0;
  f.remote = !f.error && (raw & kRtrFlag) != 0;
  f.id = raw & kExtendedIdMask;
  if (!f.extended && !f.error && f.id > kStandardIdMask) return false;
  f.dlc = dlc;
  std::copy(bytes.begin() + 8, bytes.end(), f.data.begin());
  frame = f;
  return true;
}

}  // namespace ankle::can
