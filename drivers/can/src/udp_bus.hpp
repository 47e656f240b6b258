// UDP loopback bus: SocketCAN `struct can_frame` bytes in UDP datagrams on 127.0.0.1, for
// processes on one machine (the simulator in one, the daemon in another). `udp:HOST:PORT`
// occupies ports PORT .. PORT+kUdpBusSlots−1: each node binds the first free one, announces
// itself, and sends every frame to the nodes it has heard from, so every node sees every
// frame but its own, as on a real bus, and nodes may leave and rejoin (a simulator restart)
// without a hub to lose.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>

#include "ankle/can/transport.hpp"

namespace ankle::can {

inline constexpr int kUdpBusSlots = 8;

/// Throws TransportOpenError when the host is not a loopback address or all slots are taken.
std::unique_ptr<Transport> open_udp_bus(std::string_view uri, std::string_view host_port);

}  // namespace ankle::can
