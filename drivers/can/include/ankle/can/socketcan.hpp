// SocketCAN raw transport (AF_CAN, CAN_RAW) with receive filters and error frames enabled.
// open_transport("socketcan:IFACE") opens it without filters; call this to give some.
#pragma once

#include <memory>
#include <span>
#include <string_view>

#include "ankle/can/transport.hpp"

namespace ankle::can {

struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  ///< 0 accepts everything
};

/// Opens a raw CAN socket bound to `interface` (e.g. "can0"). Throws TransportOpenError with
/// the cause when the kernel has no CAN support or the interface does not exist.
std::unique_ptr<Transport> open_socketcan(std::string_view uri, std::string_view interface,
                                          std::span<const CanFilter> filters = {});

}  // namespace ankle::can
