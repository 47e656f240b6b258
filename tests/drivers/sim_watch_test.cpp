// The nodes' watch on their master (docs/can.md): the objects a master configures (0x1016,
// 0x6007, 0x605A, 0x1029, 0x6206/0x6207), their defaults, refusals, and each node's reaction
// when the master's heartbeat stops.
#include "drivers/sim_bench.hpp"

namespace ankle::sim {
namespace {

using canopen::NmtState;
using canopen::PowerState;

TEST(SimWatch, ObjectsHaveDefaultsThatDoNotProtectAndTakeTheMastersValues) {
  Bench b;
  for (std::uint8_t node : {1, 2, 3, 10}) {
    EXPECT_EQ(b.read(node, {0x1016, 0}), 1u);
    EXPECT_EQ(b.read(node, {0x1016, 1}), 0u) << "consumer off until the master sets it";
    EXPECT_EQ(b.read(node, {0x1029, 1}), 0u);
    EXPECT_EQ(b.read(node, {0x1001, 0}), 0u);
    EXPECT_EQ(b.read(node, {0x1003, 0}), 0u);
  }
  EXPECT_EQ(b.read(1, {0x6007, 0}), 1u) << "CiA 402 default: fault";
  EXPECT_EQ(b.read(1, {0x605A, 0}), 2u);
  EXPECT_EQ(b.read(10, {0x6206, 1}), 0u) << "outputs keep their value unless configured";
  EXPECT_EQ(b.read(10, {0x6207, 1}), 0u);
  b.configure();
  EXPECT_EQ(b.read(2, {0x1016, 1}), 0x007F0096u);
  EXPECT_EQ(b.read(2, {0x6007, 0}), 3u);
  EXPECT_EQ(b.read(10, {0x6206, 1}), 1u);
  // The error history only takes 0 (clear it).
  EXPECT_EQ(b.write(1, {0x1003, 0}, 1, 1).value,
            static_cast<std::uint32_t>(canopen::SdoAbort::value_range));
  EXPECT_EQ(b.write(1, {0x1016, 0}, 2, 1).value,
            static_cast<std::uint32_t>(canopen::SdoAbort::read_only));
  EXPECT_FALSE(b.reacted(1, "lost")) << "no heartbeat of the master yet: nothing is watched";
}

TEST(SimWatch, ARefusedWriteAnswersWithItsAbortCode) {
  SimConfig c;
  c.refused_writes.push_back({2, {0x6007, 0}, 0x06090030});
  Bench b(c);
  const canopen::SdoMessage m = b.write(2, {0x6007, 0}, 3, 2);
  EXPECT_EQ(m.kind, canopen::SdoMessage::Kind::abort);
  EXPECT_EQ(m.value, 0x06090030u);
  EXPECT_EQ(b.write(1, {0x6007, 0}, 3, 2).kind, canopen::SdoMessage::Kind::download_initiate_ok);
}

TEST(SimWatch, OnTheMastersHeartbeatLossEveryNodeProtectsItself) {
  Bench b;
  b.configure();
  b.enable_and_move(20.0, 0.5);  // drive 1 at 20 mm/s; 2 and 3 enabled at rest
  ASSERT_TRUE(b.d.watching_master());
  const double last_heartbeat = b.last_heartbeat_s;
  const double x0 = b.d.leg_displacement_m(0);
  // The master falls silent: no heartbeat, no SYNC. 1 ms steps.
  while (b.now() < last_heartbeat + 0.149)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled) << "not before 150 ms";
  EXPECT_TRUE(b.d.buckle_powered());
  EXPECT_TRUE(b.sent(0x081).empty());
  // The drive keeps following its last target meanwhile (its own loop, no SYNC needed).
  EXPECT_GT(b.d.leg_displacement_m(0), x0 + 0.001);
  while (b.now() < last_heartbeat + 0.3)
    b.step(0.001);

  for (const std::uint32_t id : {0x081U, 0x082U, 0x083U, 0x08AU}) {
    const auto emcy = b.sent(id);
    ASSERT_EQ(emcy.size(), 1u) << std::hex << id << ": one EMCY per loss";
    const auto e = canopen::decode_emcy(emcy[0].second);
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(e->error_code, 0x8130);
    EXPECT_EQ(e->error_register, 0x11) << "generic + communication";
    EXPECT_GT(emcy[0].first, last_heartbeat + 0.150);
    EXPECT_LE(emcy[0].first, last_heartbeat + 0.151 + 1e-9);
    if (id == 0x08A) {
      EXPECT_EQ(e->manufacturer[0] & 1, 0) << "the EMCY shows the buckle output dropped";
    } else {
      const int sw = e->manufacturer[0] | e->manufacturer[1] << 8;
      EXPECT_EQ(canopen::decode_statusword(static_cast<std::uint16_t>(sw)),
                PowerState::quick_stop_active);
    }
  }
  for (int slot = 0; slot < 4; ++slot) {
    EXPECT_EQ(b.d.nmt_state(slot), NmtState::pre_operational) << slot;
    EXPECT_EQ(b.d.error_register(slot), 0x11) << slot;
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(b.d.drive_state(i), PowerState::switch_on_disabled) << i;
  EXPECT_FALSE(b.d.buckle_powered());
  EXPECT_EQ(b.read(1, {0x1003, 1}) & 0xFFFF, 0x8130u) << "in the error history";
  // Along its ramp, not at once: from the speed it had (the servo was still following the
  // last target) at 0.5 m/s², to rest, then switch on disabled.
  double ramp_start = -1.0, at_rest = -1.0;
  for (const auto& r : b.reactions) {
    if (r.node == 1 && r.what.find("ramping down at 0.50 m/s^2") != std::string::npos)
      ramp_start = r.t_s;
    if (r.node == 1 && r.what.find("at rest after") != std::string::npos) at_rest = r.t_s;
  }
  ASSERT_GE(ramp_start, 0.0);
  ASSERT_GE(at_rest, 0.0);
  EXPECT_GT(at_rest - ramp_start, 0.010);
  EXPECT_LT(at_rest - ramp_start, 0.041) << "20 mm/s at most: 40 ms";
  EXPECT_TRUE(b.reacted(10, "buckle released"));
  EXPECT_TRUE(b.reacted(3, "NMT pre-operational"));
  // The heartbeats say pre-operational.
  const auto hb = b.sent(0x701);
  ASSERT_FALSE(hb.empty());
  EXPECT_EQ(hb.back().second.data[0], 0x7F);

  // Pre-operational: PDOs and SYNC change nothing, the buckle stays released.
  for (int k = 0; k < 20; ++k)
    b.cycle(0x0F, {0, 0, 0}, true);
  EXPECT_EQ(b.d.drive_state(0), PowerState::switch_on_disabled);
  EXPECT_FALSE(b.d.buckle_powered());
  // The master's heartbeat is back: the communication error clears (EMCY 0x0000), the
  // node stays where it is until the master starts it.
  ASSERT_EQ(b.sent(0x081).size(), 2u);
  EXPECT_EQ(canopen::decode_emcy(b.sent(0x081)[1].second)->error_code, 0x0000);
  EXPECT_EQ(b.d.error_register(0), 0);
  EXPECT_EQ(b.d.nmt_state(0), NmtState::pre_operational);
  b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  for (const std::uint16_t cw : {0x06, 0x07, 0x0F})
    b.cycle(cw, {0, 0, 0});
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled);
  EXPECT_TRUE(b.d.buckle_powered());
}

TEST(SimWatch, AnUnconfiguredNodeKeepsItsLastTargetAndTheBuckleLocked) {
  Bench b;
  b.configure(/*watch_master=*/false);
  b.enable_and_move(20.0, 0.2);
  for (int k = 0; k < 1000; ++k)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), PowerState::operation_enabled);
  EXPECT_TRUE(b.d.buckle_powered());
  EXPECT_TRUE(b.sent(0x081).empty());
  EXPECT_EQ(b.d.nmt_state(0), NmtState::operational);
}

struct ObjectCase {
  const char* name;
  std::uint8_t node;
  ObjectAddress address;
  std::uint32_t value;
  std::size_t size;
  PowerState drive_after;  ///< drive 1's state 300 ms after the loss
  NmtState nmt_after;
  bool buckle_after;
  const char* reaction;  ///< drive 1's (or the I/O node's) line
};

// ctest lists the case by its name, not by its bytes.
void PrintTo(const ObjectCase& c, std::ostream* os) {
  *os << c.name;
}

class SimWatchObjects : public ::testing::TestWithParam<ObjectCase> {};

TEST_P(SimWatchObjects, TheReactionIsTheOneTheObjectsSay) {
  const ObjectCase& c = GetParam();
  Bench b;
  b.configure();
  EXPECT_EQ(b.write(c.node, c.address, c.value, c.size).kind,
            canopen::SdoMessage::Kind::download_initiate_ok);
  b.enable_and_move(20.0, 0.3);
  const double last = b.last_heartbeat_s;
  while (b.now() < last + 0.3)
    b.step(0.001);
  EXPECT_EQ(b.d.drive_state(0), c.drive_after) << canopen::to_string(b.d.drive_state(0));
  EXPECT_EQ(b.d.nmt_state(0), c.nmt_after);
  EXPECT_EQ(b.d.buckle_powered(), c.buckle_after);
  EXPECT_TRUE(b.reacted(c.node, c.reaction)) << c.reaction;
  EXPECT_EQ(b.sent(0x081).size(), 1u) << "the EMCY in every case";
}

INSTANTIATE_TEST_SUITE_P(Options, SimWatchObjects,
                         ::testing::Values(ObjectCase{"disable_voltage",
                                                      1,
                                                      {0x6007, 0},
                                                      2,
                                                      2,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "switch on disabled (0x6007 = 2)"},
                                           ObjectCase{"fault",
                                                      1,
                                                      {0x6007, 0},
                                                      1,
                                                      2,
                                                      PowerState::fault,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "then fault (0x6007 = 1)"},
                                           ObjectCase{"no_action",
                                                      1,
                                                      {0x6007, 0},
                                                      0,
                                                      2,
                                                      PowerState::operation_enabled,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "no reaction (0x6007 = 0)"},
                                           ObjectCase{"quick_stop_hold",
                                                      1,
                                                      {0x605A, 0},
                                                      6,
                                                      2,
                                                      PowerState::quick_stop_active,
                                                      NmtState::pre_operational,
                                                      false,
                                                      "holds in quick stop active"},
                                           ObjectCase{"stay_operational",
                                                      1,
                                                      {0x1029, 1},
                                                      1,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::operational,
                                                      false,
                                                      "at rest"},
                                           ObjectCase{"stopped",
                                                      1,
                                                      {0x1029, 1},
                                                      2,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::stopped,
                                                      false,
                                                      "NMT stopped"},
                                           ObjectCase{"outputs_kept",
                                                      10,
                                                      {0x6206, 1},
                                                      0,
                                                      1,
                                                      PowerState::switch_on_disabled,
                                                      NmtState::pre_operational,
                                                      true,
                                                      "buckle stays powered"}),
                         [](const ::testing::TestParamInfo<ObjectCase>& p) {
                           return std::string(p.param.name);
                         });

}  // namespace
}  // namespace ankle::sim
