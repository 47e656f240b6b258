// The simulated nodes' PDOs as CiA 301 describes them (../shared/canopen-expectations.md, lines
// 1-6; docs/can.md, "The simulated nodes"): the records and their sub-indices, the predefined
// COB-IDs and what ships enabled, the rules for changing a mapping, COB-ID or inhibit time,
// the transmission types, synchronous and short RPDOs, and the SYNC and EMCY COB-IDs.
#include "drivers/sim_bench.hpp"

namespace ankle::sim {
namespace {

constexpr std::uint32_t kNoSubindex = 0x06090011, kNoObject = 0x06020000, kReadOnly = 0x06010002,
                        kCannotMap = 0x06040041, kTooLong = 0x06040042, kIncompatible = 0x06040043,
                        kValueRange = 0x06090030;

TEST(SimPdo, EveryNodeHasFourRpdoAndFourTpdoRecordsWithTheirSubIndices) {
  Bench b;
  for (const std::uint8_t node : {1, 2, 3, 10}) {
    for (std::uint16_t n = 0; n < 4; ++n) {
      SCOPED_TRACE("node " + std::to_string(node) + ", PDO " + std::to_string(n + 1));
      const auto rpdo = static_cast<std::uint16_t>(0x1400 + n);
      const auto tpdo = static_cast<std::uint16_t>(0x1800 + n);
      EXPECT_EQ(b.read(node, {rpdo, 0}), 2u) << "highest sub-index";
      EXPECT_EQ(b.read(node, {rpdo, 1}) & 0x7FF, 0x200u + 0x100u * n + node);
      EXPECT_EQ(b.read(node, {rpdo, 2}), 0xFFu) << "asynchronous";
      EXPECT_EQ(b.read(node, {tpdo, 0}), 5u) << "highest sub-index";
      EXPECT_EQ(b.read(node, {tpdo, 1}) & 0x7FF, 0x180u + 0x100u * n + node);
      EXPECT_EQ(b.read(node, {tpdo, 2}), 0xFFu) << "event-driven";
      EXPECT_EQ(b.read_abort(node, {tpdo, 3}), 0u) << "inhibit time";
      EXPECT_EQ(b.read_abort(node, {tpdo, 4}), kNoSubindex) << "reserved";
      EXPECT_EQ(b.read_abort(node, {tpdo, 5}), 0u) << "event timer";
      EXPECT_EQ(b.write_abort(node, {tpdo, 0}, 5, 1), kReadOnly);
      for (const std::uint16_t map :
           {static_cast<std::uint16_t>(rpdo + 0x200), static_cast<std::uint16_t>(tpdo + 0x200)}) {
        EXPECT_LE(b.read(node, {map, 0}), 8u);
        EXPECT_EQ(b.read_abort(node, {map, 8}), 0u);
        EXPECT_EQ(b.read_abort(node, {map, 9}), kNoSubindex);
      }
    }
    EXPECT_EQ(b.read_abort(node, {0x1404, 0}), kNoObject) << "four of each";
    EXPECT_EQ(b.read_abort(node, {0x1804, 0}), kNoObject);
  }
}

TEST(SimPdo, ADriveShipsRpdo2Tpdo3AndTpdo4EnabledAsRealDrivesDo) {
  Bench b;
  auto valid = [&](std::uint8_t node, std::uint16_t comm) {
    return (b.read(node, {comm, 1}) & 0x80000000U) == 0;
  };
  for (const std::uint16_t comm : {0x1400, 0x1401, 0x1800, 0x1801, 0x1802, 0x1803})
    EXPECT_TRUE(valid(1, comm)) << std::hex << comm;
  EXPECT_FALSE(valid(1, 0x1402));
  EXPECT_FALSE(valid(1, 0x1403));
  EXPECT_EQ(b.read(1, {0x1A02, 0}), 2u);
  EXPECT_EQ(b.read(1, {0x1A02, 1}), 0x60410010u) << "statusword";
  EXPECT_EQ(b.read(1, {0x1A02, 2}), 0x60640020u) << "position actual";
  EXPECT_EQ(b.read(1, {0x1A03, 2}), 0x606C0020u) << "velocity actual";
  EXPECT_EQ(b.read(1, {0x1601, 2}), 0x60600008u) << "modes of operation";
  EXPECT_EQ(b.read(1, {0x1802, 5}), 100u) << "event timer, ms";
  // The I/O node: CiA 401's RPDO1 (outputs) and TPDO1 (inputs), nothing else.
  EXPECT_TRUE(valid(10, 0x1400));
  EXPECT_TRUE(valid(10, 0x1800));
  for (const std::uint16_t comm : {0x1401, 0x1402, 0x1403, 0x1801, 0x1802, 0x1803})
    EXPECT_FALSE(valid(10, comm)) << std::hex << comm;

  // Operational without any configuration: TPDO3 and TPDO4 go out on their event timer, and
  // RPDO2 (controlword + mode) is taken at once.
  b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  for (int k = 0; k < 500; ++k)
    b.step(0.001);
  EXPECT_NEAR(static_cast<double>(b.sent(0x382).size()), 5.0, 1.0);
  EXPECT_NEAR(static_cast<double>(b.sent(0x482).size()), 5.0, 1.0);
  b.handle(can::make_frame(0x302, std::array<std::uint8_t, 3>{0x06, 0x00, 0x08}));
  EXPECT_EQ(b.read(2, {0x6041, 0}) & 0x6F, 0x21u);
  EXPECT_EQ(b.read(2, {0x6061, 0}), 8u);
  // Switched off, they stay silent.
  b.disable_pdo(2, 0x1802);
  b.disable_pdo(2, 0x1803);
  const std::size_t before = b.sent(0x382).size() + b.sent(0x482).size();
  for (int k = 0; k < 500; ++k)
    b.step(0.001);
  EXPECT_EQ(b.sent(0x382).size() + b.sent(0x482).size(), before);
}

TEST(SimPdo, AMappingOverSixtyFourBitsIsRefused) {
  Bench b;
  b.disable_pdo(1, 0x1800);
  EXPECT_EQ(b.write_abort(1, {0x1A00, 0}, 0, 1), 0u);
  for (std::uint8_t sub = 1; sub <= 3; ++sub)
    EXPECT_EQ(b.write_abort(1, {0x1A00, sub}, 0x60640020, 4), 0u) << int(sub);
  EXPECT_EQ(b.write_abort(1, {0x1A00, 0}, 3, 1), kTooLong) << "96 bits";
  EXPECT_EQ(b.read(1, {0x1A00, 0}), 0u) << "the mapping stays off";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 0}, 9, 1), kTooLong) << "nine entries";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 0}, 2, 1), 0u) << "64 bits fit";
}

TEST(SimPdo, AMappingChangesOnlyWhileThePdoIsInvalidAndItsCountZero) {
  struct Case {
    std::uint16_t comm;
    std::uint32_t first, second;  ///< the shipped entry, another one
  };
  Bench b;
  for (const Case c :
       {Case{0x1800, 0x60410010, 0x60640020}, Case{0x1400, 0x60400010, 0x607A0020}}) {
    SCOPED_TRACE(c.comm);
    const auto map = static_cast<std::uint16_t>(c.comm + 0x200);
    ASSERT_EQ(b.read(1, {map, 0}), 1u);
    // Valid: neither the count (not even to its own value) nor an entry.
    EXPECT_EQ(b.write_abort(1, {map, 0}, 0, 1), kIncompatible);
    EXPECT_EQ(b.write_abort(1, {map, 0}, 1, 1), kIncompatible);
    EXPECT_EQ(b.write_abort(1, {map, 1}, c.first, 4), kIncompatible);
    EXPECT_EQ(b.write_abort(1, {map, 2}, c.second, 4), kIncompatible);
    // Invalid, but the count not 0: still no entry.
    b.disable_pdo(1, c.comm);
    EXPECT_EQ(b.write_abort(1, {map, 2}, c.second, 4), kIncompatible);
    EXPECT_EQ(b.read(1, {map, 2}), 0u) << "what the refusals left";
    EXPECT_EQ(b.write_abort(1, {map, 0}, 0, 1), 0u);
    EXPECT_EQ(b.write_abort(1, {map, 2}, c.second, 4), 0u);
    EXPECT_EQ(b.write_abort(1, {map, 0}, 2, 1), 0u);
    EXPECT_EQ(b.read(1, {map, 2}), c.second);
  }
}

TEST(SimPdo, CobIdAndInhibitTimeChangeOnlyWhileInvalidAndTakeNoReservedValue) {
  Bench b;
  EXPECT_EQ(b.write_abort(1, {0x1800, 1}, 0x190, 4), kValueRange) << "another CAN-ID, valid";
  EXPECT_EQ(b.write_abort(1, {0x1800, 3}, 10, 2), kValueRange) << "inhibit time, valid";
  EXPECT_EQ(b.write_abort(1, {0x1800, 5}, 10, 2), 0u) << "the event timer may change";
  EXPECT_EQ(b.write_abort(1, {0x1800, 2}, 1, 1), 0u) << "so may the transmission type";
  EXPECT_EQ(b.write_abort(1, {0x1800, 1}, 0x80000190, 4), 0u) << "invalid, then a new CAN-ID";
  EXPECT_EQ(b.write_abort(1, {0x1800, 3}, 10, 2), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1800, 1}, 0x190, 4), 0u);
  EXPECT_EQ(b.read(1, {0x1800, 1}), 0x190u);
  b.disable_pdo(1, 0x1800);
  for (const std::uint32_t restricted :
       {0x000U, 0x07FU, 0x101U, 0x581U, 0x601U, 0x6E0U, 0x701U, 0x7FFU})
    EXPECT_EQ(b.write_abort(1, {0x1800, 1}, restricted, 4), kValueRange) << std::hex << restricted;
  EXPECT_EQ(b.write_abort(1, {0x1800, 1}, 0x20000181, 4), kValueRange) << "29-bit";
  for (const std::uint32_t type : {241U, 251U, 252U, 253U})
    EXPECT_EQ(b.write_abort(1, {0x1800, 2}, type, 1), kValueRange) << type;
  for (const std::uint32_t type : {0U, 240U, 254U, 255U})
    EXPECT_EQ(b.write_abort(1, {0x1400, 2}, type, 1), 0u) << type;
}

TEST(SimPdo, AMappingNamesAnObjectThatCanGoThatWayWithItsLength) {
  Bench b;
  b.disable_pdo(1, 0x1400);
  b.disable_pdo(1, 0x1800);
  EXPECT_EQ(b.write_abort(1, {0x1600, 0}, 0, 1), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1A00, 0}, 0, 1), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1600, 1}, 0x60410010, 4), kCannotMap) << "an RPDO writes";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 1}, 0x60400010, 4), 0u) << "a TPDO reads";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 1}, 0x60410020, 4), kCannotMap) << "16 bits, not 32";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 1}, 0x60070010, 4), kCannotMap) << "not mappable";
  EXPECT_EQ(b.write_abort(1, {0x1A00, 1}, 0x77770010, 4), kCannotMap) << "no such object";
}

/// Drive 1's TPDO1 (statusword) with `type`, operational; the frames of `syncs` SYNCs.
std::vector<double> tpdo1_times(std::uint8_t type, int syncs, std::uint16_t event_timer_ms = 0) {
  Bench b;
  b.map_pdo(1, 0x1800, 0x181, {0x60410010}, type);
  b.disable_pdo(1, 0x1800);
  EXPECT_EQ(b.write_abort(1, {0x1800, 3}, 0, 2), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1800, 5}, event_timer_ms, 2), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1800, 1}, 0x181, 4), 0u);
  b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  for (int k = 0; k < syncs; ++k) {
    b.step(0.002);
    b.handle(canopen::sync_frame());
    if (k == 4) EXPECT_EQ(b.write_abort(1, {0x6040, 0}, 0x06, 2), 0u);  // a change
  }
  std::vector<double> t;
  for (const auto& [at, f] : b.sent(0x181))
    t.push_back(at);
  return t;
}

TEST(SimPdo, TransmissionTypesAsCiA301Says) {
  EXPECT_EQ(tpdo1_times(1, 10).size(), 10u) << "every SYNC";
  EXPECT_EQ(tpdo1_times(2, 10).size(), 5u) << "every second SYNC";
  EXPECT_EQ(tpdo1_times(0, 10).size(), 2u) << "acyclic: the first, then after the change";
  // Event-driven, event timer 50 ms, 0.2 s: the first, the change (20 ms in), then the timer
  // 50, 100 and 150 ms after it.
  const auto event = tpdo1_times(255, 100, 50);
  ASSERT_EQ(event.size(), 5u);
  EXPECT_NEAR(event[1] - event[0], 0.010, 1e-6);
  for (std::size_t i = 2; i < event.size(); ++i)
    EXPECT_NEAR(event[i] - event[i - 1], 0.050, 1e-6) << i;
}

TEST(SimPdo, ASynchronousRpdoTakesEffectAtTheNextSyncAnAsynchronousOneAtOnce) {
  Bench b;
  b.map_pdo(1, 0x1400, 0x201, {0x60400010}, 1);
  b.map_pdo(2, 0x1400, 0x202, {0x60400010}, 255);
  b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  b.handle(can::make_frame(0x201, std::array<std::uint8_t, 2>{0x06, 0x00}));
  b.handle(can::make_frame(0x202, std::array<std::uint8_t, 2>{0x06, 0x00}));
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x6F, 0x40u) << "waits for the SYNC";
  EXPECT_EQ(b.read(2, {0x6041, 0}) & 0x6F, 0x21u);
  b.handle(canopen::sync_frame());
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x6F, 0x21u);
}

TEST(SimPdo, AnRpdoShorterThanItsMappingIsNotProcessed) {
  Bench b;
  b.configure();
  b.handle(can::make_frame(0x201, std::array<std::uint8_t, 2>{0x06, 0x00}));
  b.handle(canopen::sync_frame());
  EXPECT_EQ(b.read(1, {0x6040, 0}), 0u);
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x6F, 0x40u);
  ASSERT_EQ(b.sent(0x081).size(), 1u);
  EXPECT_EQ(canopen::decode_emcy(b.sent(0x081)[0].second)->error_code, 0x8210)
      << "PDO not processed: length error";
  b.handle(can::make_frame(0x201, std::array<std::uint8_t, 2>{0x06, 0x00}));
  EXPECT_EQ(b.sent(0x081).size(), 1u) << "reported once";
  b.cycle(0x06, {0, 0, 0});
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x6F, 0x21u) << "a whole one is taken";
  EXPECT_EQ(canopen::decode_emcy(b.sent(0x081).back().second)->error_code, 0x0000);
}

TEST(SimPdo, TheNodesFollowTheirSyncAndEmcyCobIds) {
  Bench b;
  b.configure();
  EXPECT_EQ(b.read(1, {0x1005, 0}), 0x80u);
  EXPECT_EQ(b.write_abort(1, {0x1005, 0}, 0x40000080, 4), kValueRange) << "it makes no SYNC";
  EXPECT_EQ(b.write_abort(1, {0x1005, 0}, 0x090, 4), 0u);
  b.handle(canopen::sync_frame());
  b.handle(can::make_frame(0x090, std::array<std::uint8_t, 0>{}));
  b.handle(can::make_frame(0x090, std::array<std::uint8_t, 0>{}));
  EXPECT_EQ(b.sent(0x181).size(), 2u) << "drive 1 on 0x090";
  EXPECT_EQ(b.sent(0x182).size(), 1u) << "drive 2 on 0x080";

  EXPECT_EQ(b.read(1, {0x1014, 0}), 0x81u);
  EXPECT_EQ(b.write_abort(1, {0x1014, 0}, 0x99, 4), kValueRange) << "valid: no other CAN-ID";
  EXPECT_EQ(b.write_abort(1, {0x1014, 0}, 0x80000081, 4), 0u);
  b.d.inject({FaultKind::drive_fault, 1, 0.0});
  b.step(0.001);
  EXPECT_TRUE(b.sent(0x081).empty()) << "EMCY not valid: none sent";
  EXPECT_EQ(b.write_abort(1, {0x1014, 0}, 0x80000099, 4), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1014, 0}, 0x99, 4), 0u);
  for (const std::uint16_t cw : {0x00, 0x80})
    EXPECT_EQ(b.write_abort(1, {0x6040, 0}, cw, 2), 0u);
  ASSERT_EQ(b.sent(0x099).size(), 1u);
  EXPECT_EQ(canopen::decode_emcy(b.sent(0x099)[0].second)->error_code, 0x0000) << "reset";
}

}  // namespace
}  // namespace ankle::sim
