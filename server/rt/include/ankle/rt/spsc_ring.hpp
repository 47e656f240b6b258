// The real-time boundary's ring: commands into the control loop, telemetry and events out.
// One implementation for the whole tree, in drivers/can (ankle/can/spsc_ring.hpp), which the
// bus trace's writer uses too and drivers/ cannot include server/.
#pragma once

#include <cstddef>

#include "ankle/can/spsc_ring.hpp"

namespace ankle::rt {

/// Lock-free single-producer/single-consumer ring of fixed capacity (a power of two):
/// allocation-free, wait-free push and pop; a full ring refuses the push.
template <typename T, std::size_t Capacity>
using SpscRing = can::SpscRing<T, Capacity>;

}  // namespace ankle::rt
