// The simulated load-cell node (private to the simulator): the three legs' forces measured
// apart from the drives, as a CiA 404 measuring device would give them (0x7130:01–03, i16,
// 0.1 N). Its dictionary is ankle-sim-force.eds; TPDO1 ships with the three forces,
// event-driven. It exists only when a bus description has a `force` node (sim::describe).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ankle/sim/shipped_eds.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

class SimForceNode final : public SimNode {
 public:
  static constexpr std::uint16_t kIndexForces = 0x7130;
  explicit SimForceNode(std::uint8_t id) : SimNode(id, force_eds()) {}
  /// The force the cell of `leg` (0..2) reads at this SYNC, as the TPDO that follows carries it.
  void set_force(int leg, double n) {
    od().set<std::int16_t>(
        {kIndexForces, static_cast<std::uint8_t>(leg + 1)},
        static_cast<std::int16_t>(std::clamp(std::lround(n * 10), -32768L, 32767L)));
  }

 protected:
  // Everything is the EDS's: the node has no parameters of its own.
  void add_objects() override {}
  void on_sync(std::vector<can::Frame>& out) override {
    emit_sync_tpdos(out);
    take_sync_rpdos(out);
  }
  std::array<std::uint8_t, 5> on_master_lost() override {
    report("load cells go on measuring (nothing to stop)");
    return {0, 0, 0, 0, 0};
  }
};

}  // namespace ankle::sim
