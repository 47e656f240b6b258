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
#include "support/master_config.hpp"

namespace ankle {
namespace {

can::Frame tpdo(std::uint32_t base, std::uint8_t node, std::uint8_t dlc) {
  can::Frame f;
  f.id = base + node;
  f.dlc = dlc;
  can::put_le(f.data.data(), static_cast<std::uint16_t>(0x1234));
  can::put_le(f.data.data() + 2, static_cast<std::int32_t>(-5000));
  can::put_le(f.data.data() + 6, static_cast<std::int16_t>(-321));  // TPDO2: torque actual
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
  canopen::Master master(*bus, test::master_config());
  for (int k = 0; k < 3; ++k)
    master.handle(tpdo(canopen::kTpdo2Base, 2, 4), 1.0 + k * 0.002);  // 4 bytes, 8 mapped
  const canopen::DriveFeedback& fb = master.drive(1);
  EXPECT_EQ(fb.force_count, 0u) << "a short TPDO2 is not a force reading";
  EXPECT_EQ(fb.force_units, 0);
  ASSERT_TRUE(fb.pdo_length.active);
  EXPECT_EQ(fb.pdo_length.cob_id, 0x282);
  EXPECT_EQ(fb.pdo_length.expected_bytes, 8);
  EXPECT_EQ(fb.pdo_length.received_bytes, 4);
  const auto events = events_of(master);
  ASSERT_EQ(events.size(), 1u) << "one event at the onset, not one per frame";
  EXPECT_EQ(events[0].kind, EventKind::pdo_length);
  EXPECT_EQ(events[0].node, 2);
  EXPECT_EQ(events[0].cob_id, 0x282);
  EXPECT_EQ(events[0].expected_bytes, 8);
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
  EXPECT_EQ(master.drive(1).effort_count, 0u) << "nor its torque actual";
  master.handle(tpdo(canopen::kTpdo2Base, 2, 8), 1.02);
  EXPECT_FALSE(master.drive(1).pdo_length.active);
  EXPECT_EQ(master.drive(1).force_count, 1u);
  EXPECT_EQ(master.drive(1).force_units, 0x1234);
  // Force, velocity, then the drive's own effort (0x6077, 1 N of leg force per ‰).
  EXPECT_EQ(master.drive(1).effort_count, 1u);
  EXPECT_DOUBLE_EQ(master.drive(1).effort_n(), -321.0);
}

TEST(MasterRunTimeChecks, TheLoadCellIsCountedMissingFromTheDrivesFirstAnswer) {
  auto bus = can::open_transport("inproc:master-checks-force");
  canopen::Master master(*bus, test::master_config());
  // A cycle as the loop runs it: the SYNC, then the answers, then the next poll counts them.
  auto cycle = [&master](double t_s) {
    master.send_cycle();
    master.poll(t_s);
  };
  // Before a drive answers at all nothing is counted (boot, or a node not there yet).
  cycle(0.0);
  cycle(0.0);
  EXPECT_EQ(master.drive(0).force_missed_cycles, 0u);
  // Drive 1 answers with TPDO1 only: its force is missing from then on, cycle by cycle.
  for (std::uint32_t k = 1; k <= 4; ++k) {
    master.handle(tpdo(canopen::kTpdo1Base, 1, 6), k * 0.002);
    master.handle(tpdo(canopen::kTpdo1Base, 2, 6), k * 0.002);
    master.handle(tpdo(canopen::kTpdo2Base, 2, 8), k * 0.002);
    cycle(k * 0.002);
    EXPECT_EQ(master.drive(0).force_missed_cycles, k);
    EXPECT_EQ(master.drive(1).force_missed_cycles, 0u);
  }
  // Its first TPDO2 ends the count; a short one does not.
  master.handle(tpdo(canopen::kTpdo1Base, 1, 6), 0.012);
  master.handle(tpdo(canopen::kTpdo2Base, 1, 7), 0.012);
  cycle(0.012);
  EXPECT_EQ(master.drive(0).force_missed_cycles, 5u);
  master.handle(tpdo(canopen::kTpdo1Base, 1, 6), 0.014);
  master.handle(tpdo(canopen::kTpdo2Base, 1, 8), 0.014);
  cycle(0.014);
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
    Robot robot(unique_bus("inproc"), test::master_config(), lacking);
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
  Robot robot(unique_bus("inproc"), test::master_config(), lacking);
  EXPECT_NO_THROW(robot.boot());
}

sim::SimConfig with_quirk(sim::NodeQuirks q) {
  sim::SimConfig c;
  c.quirks.push_back(std::move(q));
  return c;
}

TEST(MasterBoot, ANodeWrongInOneWayIsRefusedNamingNodeObjectAndWhy) {
  struct Case {
    const char* name;
    sim::NodeQuirks quirk;
    const char* step;
    const char* object;
    const char* says;  ///< a phrase of the refusal's why
  };
  const Case cases[] = {
      {"a drive that is not a CiA 402 drive",
       {.node = 2, .device_type = 0x00000191},
       "identify",
       "0x1000:00",
       "is not a CiA 402 drive"},
      {"an I/O node that is not CiA 401",
       {.node = 10, .device_type = 0x00020192},
       "identify",
       "0x1000:00",
       "is not a CiA 401"},
      {"a drive without cyclic synchronous position",
       {.node = 3, .supported_drive_modes = 0x00000001},
       "drive-modes",
       "0x6502:00",
       "lack cyclic synchronous position"},
      {"a drive that does not take mode 8",
       {.node = 1, .ignores_mode = true},
       "mode",
       "0x6061:00",
       "reads 0 after 0x6060 = 8"},
      {"a TPDO2 mapping that reads back different",
       {.node = 2, .tpdo2_mapping_reads_back_different = true},
       "pdo-mapping",
       "0x1A01:01",
       "reads back"},
      {"a drive without the heartbeat consumer",
       {.node = 2, .missing_objects = {0x1016}},
       "master-heartbeat",
       "0x1016:01",
       "protects against a drive going on"},
      {"a drive without an abort connection option",
       {.node = 1, .missing_objects = {0x6007}},
       "loss-reaction",
       "0x6007:00",
       "protects against a drive holding or coasting"},
      {"an I/O node without error outputs",
       {.node = 10, .missing_objects = {0x6206}},
       "error-outputs",
       "0x6206:01",
       "buckle"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Robot robot(unique_bus("inproc"), test::master_config(), with_quirk(c.quirk));
    try {
      robot.boot();
      ADD_FAILURE() << "booted";
    } catch (const canopen::BootError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.node(), c.quirk.node) << what;
      EXPECT_EQ(e.step(), c.step) << what;
      EXPECT_EQ(e.object(), c.object) << what;
      EXPECT_NE(what.find(c.says), std::string::npos) << what;
    }
    // Refused before anything could move: no drive left switch on disabled.
    robot.sim().inspect([](const sim::SimDevice& d) {
      for (int leg = 0; leg < 3; ++leg)
        EXPECT_NE(d.drive_state(leg), PowerState::operation_enabled) << leg;
    });
  }
}

TEST(MasterBoot, ADriveWithoutTheOptionalCycleObjectsBoots) {
  // 0x60C2 and 0x1006 tell a drive the SYNC period; a drive without them takes it from the
  // SYNCs. Where present the master sets 0x60C2 to the cycle (2 ms = 2 x 10^-3 s at 500 Hz).
  Robot without(unique_bus("inproc"), test::master_config(),
                with_quirk({.node = 1, .missing_objects = {0x60C2, 0x1006}}));
  EXPECT_NO_THROW(without.boot());
  EXPECT_FALSE(without.master().identity(0).interpolation_period_set);
  EXPECT_TRUE(without.master().identity(1).interpolation_period_set);
  canopen::SdoClient sdo(without.bus());
  EXPECT_EQ(sdo.read<std::uint8_t>(2, {0x60C2, 1}), 2u);
  EXPECT_EQ(sdo.read<std::int8_t>(2, {0x60C2, 2}), -3);
}

TEST(MasterBoot, EveryPdoTheMasterDoesNotUseIsSwitchedOffAndSilentOnTheBus) {
  // The simulated drives ship RPDO2, TPDO3 and TPDO4 valid, as many real drives do.
  const std::string uri = unique_bus("inproc");
  Robot robot(uri);
  auto listener = can::open_transport(uri);  // sees every frame on the bus
  robot.boot();
  canopen::SdoClient sdo(robot.bus());
  for (const std::uint8_t node : {1, 2, 3}) {
    SCOPED_TRACE(static_cast<int>(node));
    for (const std::uint16_t comm : {0x1401, 0x1402, 0x1403, 0x1802, 0x1803})
      EXPECT_NE(sdo.read<std::uint32_t>(node, {comm, 1}) & 0x80000000U, 0u) << std::hex << comm;
  }
  for (const std::uint16_t comm : {0x1401, 0x1402, 0x1403, 0x1801, 0x1802, 0x1803})
    EXPECT_NE(sdo.read<std::uint32_t>(10, {comm, 1}) & 0x80000000U, 0u) << std::hex << comm;
  can::Frame f;
  while (!listener->receive(f, std::chrono::microseconds(0))) {
  }
  robot.run(100);  // 0.2 s of SYNCs and RPDOs
  int used = 0;
  while (!listener->receive(f, std::chrono::microseconds(0))) {
    const std::uint32_t function = f.id & 0x780;
    const std::uint32_t node = f.id & 0x7F;
    EXPECT_FALSE(node >= 1 && node <= 10 &&
                 (function == 0x300 || function == 0x380 || function == 0x400 ||
                  function == 0x480 || function == 0x500 || (function == 0x280 && node == 10)))
        << "a frame of a PDO the master does not use: 0x" << std::hex << f.id;
    used += function == canopen::kTpdo2Base ? 1 : 0;
  }
  EXPECT_GE(used, 3 * 90) << "the TPDO2s the master uses still come";
}

}  // namespace
}  // namespace ankle
