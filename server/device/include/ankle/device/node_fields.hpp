// A CANopen node's identity as text (its ids in hex, its name and versions): the one list of
// fields that the boot log's node_identified line and GET /device's nodes both show.
#pragma once

#include <array>

#include "ankle/canopen/master.hpp"
#include "ankle/device/log.hpp"

namespace ankle::daemon {

/// The identity's fields (node number and role aside), in the order both show them.
[[nodiscard]] std::array<log::Field, 8> identity_fields(const canopen::NodeIdentity& id);

}  // namespace ankle::daemon
