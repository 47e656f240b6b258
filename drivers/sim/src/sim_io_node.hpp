// The simulated CiA 401 I/O node (private to the simulator): the strap's buckle output, its
// sensor and the stop button, with the output dropped on a communication error. Its dictionary
// is ankle-sim-io.eds; its PDOs ship as CiA 401's predefined ones: RPDO1 the outputs, TPDO1 the
// inputs, event-driven.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ankle/canopen/cia401.hpp"
#include "ankle/sim/shipped_eds.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

class SimIoNode final : public SimNode {
 public:
  explicit SimIoNode(std::uint8_t id) : SimNode(id, io_eds()) {}
  bool strap_closed = true;
  double stop_until_s = -1.0;
  [[nodiscard]] bool buckle_powered() const {
    return (od().get<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}) &
            canopen::io_bit::kBuckle) != 0;
  }

 protected:
  // Everything is the EDS's (ankle-sim-io.eds): the I/O node has no parameters of its own.
  void add_objects() override {}
  void on_sync(std::vector<can::Frame>& out) override {
    const bool stop = now_s() < stop_until_s;
    od().set<std::uint8_t>(
        {canopen::kIndexDigitalInputs, 1},
        static_cast<std::uint8_t>((strap_closed ? canopen::io_bit::kStrapClosed : 0) |
                                  (stop ? canopen::io_bit::kStopPressed : 0)));
    emit_sync_tpdos(out);
    take_sync_rpdos(out);  // the outputs the master set for this cycle
  }
  std::array<std::uint8_t, 5> on_master_lost() override {
    const auto mode = od().get<std::uint8_t>({canopen::kIndexErrorModeOutputs, 1});
    const auto value = od().get<std::uint8_t>({canopen::kIndexErrorValueOutputs, 1});
    const auto before = od().get<std::uint8_t>({canopen::kIndexDigitalOutputs, 1});
    const auto after = static_cast<std::uint8_t>((before & ~mode) | (value & mode));
    od().set<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}, after);
    const std::string objects =
        " (0x6206:01 = " + std::to_string(mode) + ", 0x6207:01 = " + std::to_string(value) + ")";
    if ((before & canopen::io_bit::kBuckle) && !(after & canopen::io_bit::kBuckle))
      report("buckle released: outputs to their error values" + objects);
    else if (after & canopen::io_bit::kBuckle)
      report("buckle stays powered: the strap stays locked" + objects);
    else
      report("buckle was already released" + objects);
    // The EMCY's manufacturer bytes carry the outputs after the reaction.
    return {after, 0, 0, 0, 0};
  }
};

}  // namespace ankle::sim
