// libFuzzer target: every decoder that reads bytes from the bus or from a trace file. Checks
// that they never crash and that what decodes re-encodes to the same thing.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>

#include "ankle/can/candump.hpp"
#include "ankle/can/frame.hpp"
#include "ankle/can/transport.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/sdo.hpp"
#include "ankle/canopen/services.hpp"

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ankle;
  const std::span<const std::uint8_t> bytes(data, size);

  // Wire frames (what the UDP bus receives).
  can::Frame frame;
  if (can::decode_wire(bytes, frame)) {
    std::array<std::uint8_t, can::kWireSize> wire{};
    can::encode_wire(frame, wire);
    can::Frame again;
    check(can::decode_wire(wire, again) && again == frame);
    (void)can::decode_bus_state(frame);
    (void)canopen::decode_emcy(frame);
    (void)canopen::decode_sdo_request(frame);
    (void)canopen::decode_sdo_response(frame);
  }

  // Any 8 bytes as an SDO message of either direction.
  if (size >= 8) {
    can::Frame sdo;
    sdo.id = 0x581;
    sdo.dlc = 8;
    for (std::size_t i = 0; i < 8; ++i)
      sdo.data[i] = data[i];
    const auto request = canopen::decode_sdo_request(sdo);
    const auto response = canopen::decode_sdo_response(sdo);
    check(request.length <= 7 && response.length <= 7);
    (void)canopen::decode_statusword(static_cast<std::uint16_t>(data[0] | data[1] << 8));
  }

  // candump log lines (what the trace reader parses).
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (const auto record = can::parse_candump(text)) {
    const auto again = can::parse_candump(
        can::format_candump(record->timestamp_s, record->interface, record->frame));
    check(again.has_value() && again->frame == record->frame);
  }
  return 0;
}
