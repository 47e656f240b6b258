// The simulated device's configuration for mixed buses and for the master's checks: nodes it
// does not simulate (SimConfig::absent_nodes, `ankle-sim --omit-node`), so another CANopen stack
// can be that node, and nodes that depart from the standard in one way each
// (SimConfig::quirks, quirks.hpp).
#include "drivers/sim_bench.hpp"

namespace ankle::sim {
namespace {

using canopen::NmtState;

TEST(SimAbsentNodes, AnAbsentNodeNeitherAnswersNorSends) {
  SimConfig c;
  c.absent_nodes = {2, 10};
  SimDevice d(c);
  std::vector<can::Frame> out;
  d.power_on(out);
  std::vector<std::uint32_t> boot_ups;
  for (const auto& f : out)
    boot_ups.push_back(f.id);
  EXPECT_EQ(boot_ups, (std::vector<std::uint32_t>{0x701, 0x703})) << "boot-ups of 1 and 3 only";
  EXPECT_TRUE(d.simulates(0));
  EXPECT_FALSE(d.simulates(1));
  EXPECT_TRUE(d.simulates(2));
  EXPECT_FALSE(d.simulates(3));

  // SDO, heartbeat producer, NMT start, SYNC and a fault aimed at it: nothing from node 2 or 10.
  const std::uint8_t period[] = {100, 0};
  for (const std::uint8_t node : {1, 2, 3, 10})
    d.handle(canopen::sdo_download_expedited(node, {0x1017, 0}, period), out);
  d.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0), out);
  d.inject({FaultKind::drive_fault, 2, 0.1});
  d.inject({FaultKind::node_reboot, 2, 0.2});
  for (int k = 1; k <= 200; ++k) {
    d.advance_to(k * 0.002, out);
    d.handle(canopen::sync_frame(), out);
  }
  std::size_t from_present = 0;
  for (const auto& f : out) {
    const std::uint32_t node = f.id & 0x7F;
    EXPECT_TRUE(node == 1 || node == 3) << std::hex << "frame 0x" << f.id;
    from_present += node == 1 || node == 3;
  }
  EXPECT_GT(from_present, 10u) << "the simulated nodes answer and send as before";
  EXPECT_EQ(d.nmt_state(0), NmtState::operational);
  EXPECT_EQ(d.nmt_state(2), NmtState::operational);
  EXPECT_EQ(d.drive_state(1), canopen::PowerState::not_ready_to_switch_on) << "never powered";
}

TEST(SimAbsentNodes, OnlyNodesTheDeviceHasCanBeAbsent) {
  SimConfig c;
  c.absent_nodes = {4};
  try {
    SimDevice d(c);
    FAIL() << "accepted node 4";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("absent node 4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ankle::sim
