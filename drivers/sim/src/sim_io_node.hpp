// The simulated CiA 401 I/O node (private to the simulator): the strap's buckle output, its
// sensor and the stop button, with the output dropped on a communication error. Its PDOs ship
// as CiA 401's predefined ones: RPDO1 the outputs, TPDO1 the inputs, event-driven.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ankle/canopen/cia401.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

namespace detail {
constexpr std::uint32_t kDeviceTypeIo = 0x00000191;  // CiA 401
}  // namespace detail

class SimIoNode final : public SimNode {
 public:
  explicit SimIoNode(std::uint8_t id)
      : SimNode(id, detail::kDeviceTypeIo, "ankle-sim strap/stop I/O") {}
  bool strap_closed = true;
  double stop_until_s = -1.0;
  [[nodiscard]] bool buckle_powered() const {
    return (od().get<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}) &
            canopen::io_bit::kBuckle) != 0;
  }

 protected:
  void add_objects() override {
    using Access = ObjectDictionary::Access;
    PdoDefaults rpdos{}, tpdos{};
    rpdos[0] = {true, 0xFF, 0, 0, {0x62000108}};
    tpdos[0] = {true, 0xFF, 0, 0, {0x60000108}};
    add_pdo_objects(rpdos, tpdos);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalInputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalInputs, 1}, Access::read_only, 0, true);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}, Access::read_write, 0, true);
    // Outputs keep their value on a communication error until the master says otherwise:
    // left so, the buckle would stay locked on the foot of a patient whose master is gone.
    od().add_value<std::uint8_t>({canopen::kIndexErrorModeOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexErrorModeOutputs, 1}, Access::read_write, 0);
    od().add_value<std::uint8_t>({canopen::kIndexErrorValueOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexErrorValueOutputs, 1}, Access::read_write, 0);
  }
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
