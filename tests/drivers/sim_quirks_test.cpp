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

// ---- quirks: a node wrong in exactly one way ---------------------------------------------

SimConfig with_quirks(NodeQuirks q) {
  SimConfig c;
  c.quirks.push_back(std::move(q));
  return c;
}

/// Configured as the master does, then `cycles` 2 ms cycles of SYNC, the drives enabled by
/// the first three (shutdown, switch on, enable operation).
void run(Bench& b, int cycles) {
  constexpr std::array<std::uint16_t, 3> kEnable{0x06, 0x07, 0x0F};
  b.configure();
  for (int k = 0; k < cycles; ++k)
    b.cycle(k < 3 ? kEnable[static_cast<std::size_t>(k)] : 0x0F, {0, 0, 0});
}

TEST(SimQuirks, Tpdo2BytesSendsThatManyBytesWhateverIsMapped) {
  NodeQuirks q;
  q.node = 2;
  q.tpdo2_bytes = 4;
  Bench b(with_quirks(q));
  run(b, 20);
  EXPECT_EQ(b.read(2, {0x1A01, 0}), 2u) << "the mapping is the master's: 6 bytes";
  ASSERT_EQ(b.sent(0x282).size(), 20u);
  for (const auto& [t, f] : b.sent(0x282))
    EXPECT_EQ(f.dlc, 4);
  for (const auto& [t, f] : b.sent(0x281))
    EXPECT_EQ(f.dlc, 6) << "the other drives as mapped";
}

TEST(SimQuirks, NoTpdo2SendsNoneThoughMappedAndValid) {
  NodeQuirks q;
  q.node = 3;
  q.no_tpdo2 = true;
  Bench b(with_quirks(q));
  run(b, 20);
  EXPECT_EQ(b.read(3, {0x1801, 1}), 0x283u) << "valid";
  EXPECT_EQ(b.read(3, {0x1A01, 0}), 2u);
  EXPECT_TRUE(b.sent(0x283).empty());
  EXPECT_EQ(b.sent(0x183).size(), 20u) << "its TPDO1 goes out";
  EXPECT_EQ(b.sent(0x281).size(), 20u);
}

TEST(SimQuirks, Tpdo2StopsAtItsTime) {
  NodeQuirks q;
  q.node = 1;
  q.tpdo2_stops_at_s = 0.1;
  Bench b(with_quirks(q));
  run(b, 100);  // 0.2 s
  const auto tpdo2 = b.sent(0x281);
  ASSERT_FALSE(tpdo2.empty());
  EXPECT_LT(tpdo2.back().first, 0.1);
  EXPECT_GT(tpdo2.back().first, 0.1 - 0.0021) << "until then, every SYNC";
  EXPECT_EQ(b.sent(0x282).size(), 100u);
  EXPECT_EQ(b.sent(0x181).size(), 100u);
}

TEST(SimQuirks, IgnoresModeAcceptsModeEightButStaysInModeZero) {
  NodeQuirks q;
  q.node = 1;
  q.ignores_mode = true;
  Bench b(with_quirks(q));
  run(b, 10);
  EXPECT_EQ(b.read(1, {0x6060, 0}), 8u) << "accepted";
  EXPECT_EQ(b.read(1, {0x6061, 0}), 0u) << "but not taken";
  EXPECT_EQ(b.read(2, {0x6061, 0}), 8u);
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled);
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x1000, 0u) << "it does not follow the target";
  EXPECT_EQ(b.read(2, {0x6041, 0}) & 0x1000, 0x1000u);
  for (int k = 1; k <= 100; ++k)
    b.cycle(0x0F, {k * 20, k * 20, 0});
  EXPECT_NEAR(b.d.leg_displacement_m(0), 0.0, 1e-9) << "so a target moves nothing";
  EXPECT_GT(b.d.leg_displacement_m(1), 0.0005);
}

TEST(SimQuirks, DeviceTypeAndSupportedDriveModesReadAsGiven) {
  SimConfig c;
  NodeQuirks io_type;
  io_type.node = 1;
  io_type.device_type = 0x00000191;
  NodeQuirks no_csp;
  no_csp.node = 2;
  no_csp.supported_drive_modes = 0x00000001;  // profile position only
  c.quirks = {io_type, no_csp};
  Bench b(c);
  EXPECT_EQ(b.read(1, {0x1000, 0}), 0x00000191u);
  EXPECT_EQ(b.read(2, {0x1000, 0}), 0x00020192u);
  EXPECT_EQ(b.read(2, {0x6502, 0}), 0x00000001u);
  EXPECT_EQ(b.read(3, {0x6502, 0}), 0x00000080u) << "CSP (bit 7)";
  // Kept over a reset, as firmware keeps them.
  b.handle(canopen::nmt_frame(canopen::NmtCommand::reset_node, 0));
  EXPECT_EQ(b.read(1, {0x1000, 0}), 0x00000191u);
  EXPECT_EQ(b.read(2, {0x6502, 0}), 0x00000001u);
}

TEST(SimQuirks, MissingObjectsAbortEveryAccess) {
  NodeQuirks q;
  q.node = 2;
  q.missing_objects = {0x1016, 0x6007, 0x60C2, 0x2100};
  Bench b(with_quirks(q));
  for (const ObjectAddress a :
       {ObjectAddress{0x1016, 0}, ObjectAddress{0x1016, 1}, ObjectAddress{0x6007, 0},
        ObjectAddress{0x60C2, 1}, ObjectAddress{0x2100, 0}}) {
    SCOPED_TRACE(canopen::to_string(a));
    EXPECT_EQ(b.read_abort(2, a), 0x06020000u);
    EXPECT_EQ(b.write_abort(2, a, 0, 1), 0x06020000u) << "before its length is looked at";
    EXPECT_EQ(b.read_abort(1, a), 0u) << "the other nodes have it";
  }
  // A segmented download is refused at its start.
  EXPECT_EQ(Bench::abort_code(b.exchange(2, canopen::sdo_download_initiate(2, {0x6007, 0}, 8))),
            0x06020000u);
  // Nor can it be mapped: a drive without the load cell refuses the master's TPDO2.
  for (const std::uint8_t node : {1, 2}) {
    b.disable_pdo(node, 0x1801);
    EXPECT_EQ(b.write_abort(node, {0x1A01, 0}, 0, 1), 0u);
    EXPECT_EQ(b.write_abort(node, {0x1A01, 1}, 0x21000010, 4), node == 2 ? 0x06040041u : 0u);
  }
}

TEST(SimQuirks, Tpdo2MappingReadsBackDifferentWhileFramesGoOutAsMapped) {
  NodeQuirks q;
  q.node = 1;
  q.tpdo2_mapping_reads_back_different = true;
  Bench b(with_quirks(q));
  run(b, 10);
  EXPECT_EQ(b.read(1, {0x1A01, 1}), 0x21000110u) << "sub-index 0x01 reported for 0x00";
  EXPECT_EQ(b.read(1, {0x1A01, 2}), 0x606C0020u) << "the other entries read true";
  EXPECT_EQ(b.read(2, {0x1A01, 1}), 0x21000010u);
  // The frames carry the load cell's force (0x2100:00) as really mapped.
  b.cycle(0x0F, {0, 0, 0});
  const can::Frame last = b.sent(0x281).back().second;
  EXPECT_EQ(last.dlc, 6);
  EXPECT_EQ(static_cast<std::uint32_t>(last.data[0] | last.data[1] << 8),
            b.read(1, {0x2100, 0}) & 0xFFFF);
}

TEST(SimQuirks, OnlyNodesTheDeviceHasCanHaveQuirks) {
  NodeQuirks q;
  q.node = 7;
  EXPECT_THROW(SimDevice d(with_quirks(q)), std::invalid_argument);
}

}  // namespace
}  // namespace ankle::sim
