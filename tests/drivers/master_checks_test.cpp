// What the master checks (docs/can.md, "What the master checks"): at run time every received
// PDO's length against its mapping and the load cell's TPDO2 counted per SYNC; at boot, as CiA
// 302 does it, the device type, identity, drive modes, the mapping read back, CSP confirmed, the
// PDOs it does not use switched off, and every object the safety design needs, each refusal
// naming node, object and why.
#include <gtest/gtest.h>

#include <string>

#include "ankle/can/little_endian.hpp"
#include "ankle/canopen/master.hpp"
#include "canopen_robot.hpp"

namespace ankle {
namespace {

can::Frame tpdo(std::uint32_t base, std::uint8_t node, std::uint8_t dlc) {
  can::Frame f;
  f.id = base + node;
  f.dlc = dlc;
  can::put_le(f.data.data(), static_cast<std::uint16_t>(0x1234));
  can::put_le(f.data.data() + 2, static_cast<std::int32_t>(-5000));
  return f;
}

std::vector<MasterEvent> events_of(canopen::Master& m) {
  std::vector<MasterEvent> out;
  MasterEvent e;
  while (m.pop_event(e))
    out.push_back(e);
  return out;
}

TEST(MasterRunTimeChecks, APdoOfAnotherLengthThanMappedIsNotReadAndIsNamedOnce) {
  auto bus = can::open_transport("inproc:master-checks-length");
  canopen::Master master(*bus, {});
  for (int k = 0; k < 3; ++k)
    master.handle(tpdo(canopen::kTpdo2Base, 2, 4), 1.0 + k * 0.002);  // 4 bytes, 6 mapped
  const canopen::DriveFeedback& fb = master.drive(1);
  EXPECT_EQ(fb.tpdo2_count, 0u) << "a short TPDO2 is not a force reading";
  EXPECT_EQ(fb.force_decinewton, 0);
  ASSERT_TRUE(fb.pdo_length.active);
  EXPECT_EQ(fb.pdo_length.cob_id, 0x282);
  EXPECT_EQ(fb.pdo_length.expected_bytes, 6);
  EXPECT_EQ(fb.pdo_length.received_bytes, 4);
  const auto events = events_of(master);
  ASSERT_EQ(events.size(), 1u) << "one event at the onset, not one per frame";
  EXPECT_EQ(events[0].kind, EventKind::pdo_length);
  EXPECT_EQ(events[0].node, 2);
  EXPECT_EQ(events[0].cob_id, 0x282);
  EXPECT_EQ(events[0].expected_bytes, 6);
  EXPECT_EQ(events[0].received_bytes, 4);
  EXPECT_EQ(canopen::to_string(EventKind::pdo_length), "pdo_length");

  // Longer than mapped is as wrong as shorter: the extra bytes are something else.
  master.handle(tpdo(canopen::kTpdo1Base, 1, 8), 1.01);
  EXPECT_EQ(master.drive(0).tpdo1_count, 0u);
  EXPECT_TRUE(master.drive(0).pdo_length.active);
  master.handle(tpdo(canopen::kTpdo1Base, 10, 2), 1.01);  // the I/O node maps 1 byte
  EXPECT_EQ(master.io().count, 0u);
  EXPECT_TRUE(master.io().pdo_length.active);
  EXPECT_EQ(master.io().pdo_length.cob_id, 0x18A);

  // A frame of the mapped length is read and ends the fault of that PDO.
  master.handle(tpdo(canopen::kTpdo2Base, 2, 6), 1.02);
  EXPECT_FALSE(master.drive(1).pdo_length.active);
  EXPECT_EQ(master.drive(1).tpdo2_count, 1u);
  EXPECT_EQ(master.drive(1).force_decinewton, 0x1234);
}

TEST(MasterRunTimeChecks, TheLoadCellIsCountedMissingFromTheDrivesFirstAnswer) {
  auto bus = can::open_transport("inproc:master-checks-force");
  canopen::Master master(*bus, {});
  // Before a drive answers at all nothing is counted (boot, or a node not there yet).
  master.send_cycle();
  master.send_cycle();
  EXPECT_EQ(master.drive(0).force_missed_cycles, 0u);
  // Drive 1 answers with TPDO1 only: its force is missing from then on, cycle by cycle.
  for (std::uint32_t k = 1; k <= 4; ++k) {
    master.handle(tpdo(canopen::kTpdo1Base, 1, 6), k * 0.002);
    master.handle(tpdo(canopen::kTpdo1Base, 2, 6), k * 0.002);
    master.handle(tpdo(canopen::kTpdo2Base, 2, 6), k * 0.002);
    master.send_cycle();
    EXPECT_EQ(master.drive(0).force_missed_cycles, k);
    EXPECT_EQ(master.drive(1).force_missed_cycles, 0u);
  }
  // Its first TPDO2 ends the count; a short one does not.
  master.handle(tpdo(canopen::kTpdo1Base, 1, 6), 0.012);
  master.handle(tpdo(canopen::kTpdo2Base, 1, 5), 0.012);
  master.send_cycle();
  EXPECT_EQ(master.drive(0).force_missed_cycles, 5u);
  master.handle(tpdo(canopen::kTpdo1Base, 1, 6), 0.014);
  master.handle(tpdo(canopen::kTpdo2Base, 1, 6), 0.014);
  master.send_cycle();
  EXPECT_EQ(master.drive(0).force_missed_cycles, 0u);
}

TEST(MasterBoot, ReadsAndKeepsEveryNodesIdentity) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  canopen::SdoClient sdo(robot.bus());
  for (int slot = 0; slot <= canopen::kDriveCount; ++slot) {
    const canopen::NodeIdentity& id = robot.master().identity(slot);
    const std::uint8_t node = robot.master().node_of(slot);
    SCOPED_TRACE(static_cast<int>(node));
    EXPECT_EQ(id.node, node);
    EXPECT_EQ(id.device_type & 0xFFFF, slot < canopen::kDriveCount ? 0x192u : 0x191u);
    EXPECT_EQ(id.vendor_id, sdo.read<std::uint32_t>(node, {0x1018, 1}));
    EXPECT_FALSE(id.device_name.empty()) << "0x1008";
    if (slot < canopen::kDriveCount) EXPECT_NE(id.supported_drive_modes & (1u << 7), 0u);
  }
}

TEST(MasterBoot, ASafetyObjectTheNodeLacksIsRefusedSayingWhatItProtectsAgainst) {
  struct Case {
    std::uint8_t node;
    canopen::ObjectAddress address;
    const char* step;
    const char* protects;  ///< a phrase of the refusal's why
  };
  for (const Case& c : {Case{2, {0x1016, 1}, "master-heartbeat", "when the master dies"},
                        Case{1, {0x6007, 0}, "loss-reaction", "when the master is lost"},
                        Case{3, {0x605A, 0}, "quick-stop", "quick stop"},
                        Case{2, {0x1029, 1}, "error-behaviour", "communication error"},
                        Case{10, {0x6206, 1}, "error-outputs", "buckle"},
                        Case{1, {0x1017, 0}, "heartbeat", "dies or is cut off"}}) {
    SCOPED_TRACE(canopen::to_string(c.address));
    sim::SimConfig lacking;
    lacking.refused_writes.push_back(
        {c.node, c.address, static_cast<std::uint32_t>(canopen::SdoAbort::no_object)});
    Robot robot(unique_bus("inproc"), {}, lacking);
    try {
      robot.boot();
      ADD_FAILURE() << "booted";
    } catch (const canopen::BootError& e) {
      EXPECT_EQ(e.node(), c.node);
      EXPECT_EQ(e.step(), c.step);
      EXPECT_EQ(e.object(), canopen::to_string(c.address));
      EXPECT_EQ(e.abort_code(), 0x06020000u);
      const std::string what = e.what();
      EXPECT_NE(what.find("protects against"), std::string::npos) << what;
      EXPECT_NE(what.find(c.protects), std::string::npos) << what;
    }
  }
}

TEST(MasterBoot, AnOptionalObjectTheNodeLacksIsNoRefusal) {
  // 0x1006 (communication cycle period) informs a drive of the SYNC period; a drive without it
  // takes the period from the SYNCs themselves.
  sim::SimConfig lacking;
  for (const std::uint8_t node : {1, 2, 3})
    lacking.refused_writes.push_back(
        {node, {0x1006, 0}, static_cast<std::uint32_t>(canopen::SdoAbort::no_object)});
  Robot robot(unique_bus("inproc"), {}, lacking);
  EXPECT_NO_THROW(robot.boot());
}

}  // namespace
}  // namespace ankle
