// SocketCAN raw transport (AF_CAN, CAN_RAW): receive filters in the kernel (CAN_RAW_FILTER),
// error frames enabled (controller state, bus-off, restarted), sends that never block (the
// control loop calls them), and the errno of a failed send or receive reported as it is
// (ENETDOWN when the interface goes down, ENOBUFS when its transmit queue is full).
#pragma once

#include <memory>
#include <span>
#include <string_view>

#include "ankle/can/transport.hpp"

namespace ankle::can {

/// Opens a raw CAN socket bound to `interface` (e.g. "can0"); no filters: every data frame.
/// Throws TransportOpenError with the cause when the kernel has no CAN support or the
/// interface does not exist.
std::unique_ptr<Transport> open_socketcan(std::string_view uri, std::string_view interface,
                                          std::span<const CanFilter> filters = {});

}  // namespace ankle::can
