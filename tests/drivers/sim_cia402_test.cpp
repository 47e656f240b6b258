// The simulated drives as CiA 402 CSP drives (../shared/canopen-expectations.md, lines 7-34 and
// the objects a CSP drive has; docs/can.md, "The simulated nodes"): the power state machine by
// SDO in every NMT state where SDO works, with and without SYNC; value checks (0x06090030); the
// objects and their defaults; statusword bit 12 in CSP; software position limits, polarity,
// the decelerations and the error code.
#include "drivers/sim_bench.hpp"

namespace ankle::sim {
namespace {

constexpr std::uint32_t kValueRange = 0x06090030, kNoObject = 0x06020000;

struct NmtContext {
  const char* name;
  bool operational;
  bool sync;  ///< a SYNC (and 2 ms) between the writes
};
void PrintTo(const NmtContext& c, std::ostream* os) {
  *os << c.name;
}

class SimStateMachineBySdo : public ::testing::TestWithParam<NmtContext> {};

TEST_P(SimStateMachineBySdo, EveryTransitionTakesEffectAtOnce) {
  const NmtContext& c = GetParam();
  Bench b;
  if (c.operational) b.handle(canopen::nmt_frame(canopen::NmtCommand::start, 0));
  struct Step {
    std::uint16_t controlword, status;  ///< 0x6041 & 0x006F after it
  };
  for (const Step s :
       {Step{0x0006, 0x0021}, Step{0x0007, 0x0023}, Step{0x000F, 0x0027}, Step{0x0007, 0x0023},
        Step{0x000F, 0x0027}, Step{0x0006, 0x0021}, Step{0x000F, 0x0027}, Step{0x0006, 0x0021}}) {
    SCOPED_TRACE(s.controlword);
    if (c.sync) {
      b.step(0.002);
      b.handle(canopen::sync_frame());
    }
    for (std::uint8_t node : {1, 2, 3}) {
      EXPECT_EQ(b.write_abort(node, {0x6040, 0}, s.controlword, 2), 0u);
      EXPECT_EQ(b.read(node, {0x6041, 0}) & 0x006F, s.status) << "node " << int(node);
    }
  }
  EXPECT_EQ(b.d.nmt_state(0), c.operational ? NmtState::operational : NmtState::pre_operational);
}

INSTANTIATE_TEST_SUITE_P(Nmt, SimStateMachineBySdo,
                         ::testing::Values(NmtContext{"pre_operational", false, false},
                                           NmtContext{"pre_operational_with_sync", false, true},
                                           NmtContext{"operational", true, false},
                                           NmtContext{"operational_with_sync", true, true}),
                         [](const ::testing::TestParamInfo<NmtContext>& p) {
                           return std::string(p.param.name);
                         });

TEST(SimCia402, ValuesOutsideTheirRangeAreRefused) {
  Bench b;
  EXPECT_EQ(b.write_abort(1, {0x6060, 0}, 8, 1), 0u);
  EXPECT_EQ(b.read(1, {0x6061, 0}), 8u) << "at once";
  EXPECT_EQ(b.write_abort(1, {0x6060, 0}, 99, 1), kValueRange) << "no such mode";
  EXPECT_EQ(b.write_abort(1, {0x6098, 0}, 3, 1), kValueRange) << "homing on the home switch: none";
  EXPECT_EQ(b.write_abort(1, {0x6098, 0}, 35, 1), 0u) << "homing on the current position";
  EXPECT_EQ(b.write_abort(1, {0x6060, 0}, 1, 1), kValueRange) << "profile position: none";
  for (const std::uint16_t pp : {0x6081, 0x6083})
    EXPECT_EQ(b.read_abort(1, {pp, 0}), kNoObject) << std::hex << pp;
  EXPECT_EQ(b.read(1, {0x6060, 0}), 8u);
  EXPECT_EQ(b.read(1, {0x6061, 0}), 8u) << "the refusals changed nothing";
  EXPECT_EQ(b.write_abort(1, {0x6060, 0}, 0, 1), 0u) << "no mode";

  struct Refused {
    ObjectAddress a;
    std::uint32_t value;
    std::size_t size;
  };
  for (const Refused r :
       {Refused{{0x6007, 0}, 9, 2}, Refused{{0x6007, 0}, 0xFFFF, 2}, Refused{{0x605A, 0}, 9, 2},
        Refused{{0x607E, 0}, 0x01, 1}, Refused{{0x6084, 0}, 0, 4}, Refused{{0x6085, 0}, 0, 4},
        Refused{{0x60C2, 1}, 0, 1}, Refused{{0x60C2, 2}, 1, 1}, Refused{{0x60C2, 2}, 0xF9, 1},
        Refused{{0x1029, 1}, 3, 1}, Refused{{0x1016, 1}, 0x017F0096, 4}}) {
    SCOPED_TRACE(canopen::to_string(r.a) + " = " + std::to_string(r.value));
    const std::uint32_t before = b.read(1, r.a);
    EXPECT_EQ(b.write_abort(1, r.a, r.value, r.size), kValueRange);
    EXPECT_EQ(b.read(1, r.a), before);
  }
  EXPECT_EQ(b.read(1, {0x6007, 0}), 1u) << "still its default";
  for (const std::uint32_t option : {0U, 1U, 2U, 3U})
    EXPECT_EQ(b.write_abort(1, {0x6007, 0}, option, 2), 0u) << option;
}

TEST(SimCia402, HasTheObjectsOfACspDrive) {
  Bench b;
  for (const std::uint8_t node : {1, 10}) {
    EXPECT_EQ(b.read(node, {0x1005, 0}), 0x80u) << "COB-ID SYNC";
    EXPECT_EQ(b.read(node, {0x1014, 0}), 0x80u + node) << "COB-ID EMCY";
    EXPECT_FALSE(b.read_bytes(node, {0x1009, 0}).empty()) << "hardware version";
    const auto software = b.read_bytes(node, {0x100A, 0});
    EXPECT_EQ(std::string(software.begin(), software.end()), "ankle-sim 1");
    EXPECT_EQ(b.read(node, {0x1018, 0}), 4u);
    EXPECT_EQ(b.read(node, {0x1018, 4}), node) << "serial";
  }
  EXPECT_EQ(b.read(1, {0x1018, 2}), 0x192u) << "product: the profile";
  EXPECT_EQ(b.read(1, {0x603F, 0}), 0u) << "error code";
  EXPECT_EQ(b.read(1, {0x6502, 0}), 0xA0u) << "CSP (bit 7) and homing (bit 5)";
  for (const std::uint16_t homing : {0x607C, 0x6098, 0x609A})
    EXPECT_EQ(b.read_abort(1, {homing, 0}), 0u) << std::hex << homing;
  EXPECT_EQ(b.read(1, {0x6099, 0}), 2u) << "homing speeds: switch, zero";
  EXPECT_EQ(b.read(1, {0x6098, 0}), 37u) << "homing on the current position";
  EXPECT_EQ(b.read(1, {0x607D, 0}), 2u);
  EXPECT_EQ(static_cast<std::int32_t>(b.read(1, {0x607D, 1})), -100000) << "the leg's stroke";
  EXPECT_EQ(static_cast<std::int32_t>(b.read(1, {0x607D, 2})), 100000);
  EXPECT_EQ(b.read(1, {0x607E, 0}), 0u) << "polarity";
  EXPECT_EQ(b.read(1, {0x6084, 0}), 500000u) << "µm/s²";
  EXPECT_EQ(b.read(1, {0x6085, 0}), 500000u);
  for (const std::uint16_t factor : {0x608F, 0x6090, 0x6091, 0x6092}) {
    EXPECT_EQ(b.read(1, {factor, 0}), 2u) << std::hex << factor;
    EXPECT_GT(b.read(1, {factor, 1}), 0u) << std::hex << factor;
    EXPECT_EQ(b.write_abort(1, {factor, 1}, 1, 4), 0x06010002u) << "fixed";
  }
  // 0x60C2 (value × 10^index s) follows 0x1006 until it is written itself.
  EXPECT_EQ(b.read(1, {0x60C2, 0}), 2u);
  EXPECT_EQ(b.read(1, {0x60C2, 1}), 2u);
  EXPECT_EQ(b.read(1, {0x60C2, 2}), 0xFDu) << "-3: 2 ms";
  EXPECT_EQ(b.write_abort(1, {0x1006, 0}, 2500, 4), 0u);
  EXPECT_EQ(b.read(1, {0x60C2, 1}), 25u);
  EXPECT_EQ(b.read(1, {0x60C2, 2}), 0xFCu) << "-4: 2.5 ms";
  EXPECT_EQ(b.write_abort(1, {0x60C2, 1}, 4, 1), 0u);
  EXPECT_EQ(b.write_abort(1, {0x60C2, 2}, 0xFD, 1), 0u);
  EXPECT_EQ(b.write_abort(1, {0x1006, 0}, 1000, 4), 0u);
  EXPECT_EQ(b.read(1, {0x60C2, 1}), 4u) << "the master's 0x60C2 stands";
}

/// Configured as the master does, enabled, then `cycles` cycles with drive 1 at `target_um`.
void enable_and_hold(Bench& b, std::int32_t target_um, int cycles) {
  b.configure();
  for (const std::uint16_t cw : {0x06, 0x07, 0x0F})
    b.cycle(cw, {0, 0, 0});
  for (int k = 1; k <= cycles; ++k)
    b.cycle(0x0F, {static_cast<std::int32_t>(std::min(k * 20, std::abs(target_um)) *
                                             (target_um < 0 ? -1 : 1)),
                   0, 0});
}

TEST(SimCia402, StatuswordBit12WhileTheDriveFollowsTheTargetInCsp) {
  Bench b;
  enable_and_hold(b, 1000, 50);
  const auto last = b.sent(0x181).back().second;
  EXPECT_EQ((last.data[0] | last.data[1] << 8) & 0x106F, 0x1027) << "enabled, following";
  EXPECT_EQ(b.read(2, {0x6041, 0}) & 0x1000, 0x1000u);
  // Enabled in no mode (0): it follows nothing.
  EXPECT_EQ(b.write_abort(3, {0x6060, 0}, 0, 1), 0u);
  EXPECT_EQ(b.read(3, {0x6041, 0}) & 0x106F, 0x0027u);
  b.cycle(0x07, {0, 0, 0});  // disable operation
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x106F, 0x0023u);
}

// The drive's torque actual (0x6077, 1 N of leg force per ‰) is what its motor carries: the leg's
// load within the screw's friction while powered, 0 switched off (the brake holds the leg).
TEST(SimCia402, OnlyAPoweredDriveReportsAnEffort) {
  SimConfig pushing;  // a patient who pushes on α: legs 1 and 2 carry ±48 N
  pushing.patient.effort[0].kind = EffortKind::constant;
  pushing.patient.effort[0].torque_nm = 10.0;
  Bench b(pushing);
  b.configure();
  for (int k = 0; k < 20; ++k)
    b.cycle(0x06, {0, 0, 0});  // ready to switch on: no current
  for (std::uint8_t node : {1, 2}) {
    EXPECT_GT(std::abs(b.d.leg_force_n(node - 1)), 20.0) << "the leg carries a load";
    EXPECT_EQ(b.read(node, {0x6077, 0}), 0u) << "node " << int(node);
  }
  enable_and_hold(b, 0, 20);
  for (std::uint8_t node : {1, 2}) {
    const auto effort = static_cast<std::int16_t>(b.read(node, {0x6077, 0}));
    EXPECT_NEAR(effort, b.d.leg_force_n(node - 1), 5.0 + 1.0)  // the friction, 5 N
        << "node " << int(node);
  }
  b.cycle(0x07, {0, 0, 0});  // disable operation: switched on, the motor off
  b.cycle(0x07, {0, 0, 0});
  EXPECT_EQ(b.read(1, {0x6077, 0}), 0u);
}

TEST(SimCia402, TheTargetStaysWithinTheSoftwarePositionLimits) {
  Bench b;
  EXPECT_EQ(b.write_abort(1, {0x607D, 2}, 2000, 4), 0u);
  enable_and_hold(b, 5000, 1000);
  EXPECT_NEAR(b.d.leg_displacement_m(0), 0.002, 2e-5);
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x0800, 0x0800u) << "internal limit active";
  EXPECT_EQ(b.read(2, {0x6041, 0}) & 0x0800, 0u);
}

TEST(SimCia402, PolarityReversesPositionAndVelocity) {
  Bench b;
  EXPECT_EQ(b.write_abort(1, {0x607E, 0}, 0xC0, 1), 0u);
  enable_and_hold(b, -2000, 1000);
  EXPECT_NEAR(b.d.leg_displacement_m(0), 0.002, 2e-5) << "the leg moves the other way";
  EXPECT_NEAR(static_cast<std::int32_t>(b.read(1, {0x6064, 0})), -2000, 20);
}

TEST(SimCia402, AQuickStopRampsAtItsDeceleration) {
  for (const std::int16_t option : {2, 1}) {
    SCOPED_TRACE(option);
    Bench b;
    EXPECT_EQ(b.write_abort(1, {0x6085, 0}, 1000000, 4), 0u);
    EXPECT_EQ(b.write_abort(1, {0x6084, 0}, 250000, 4), 0u);
    b.configure();
    EXPECT_EQ(b.write_abort(1, {0x605A, 0}, static_cast<std::uint32_t>(option), 2), 0u);
    b.enable_and_move(20.0, 0.3);
    b.cycle(0x02, {0, 0, 0});  // quick stop
    EXPECT_TRUE(b.reacted(1, option == 2 ? "ramping down at 1.00 m/s^2" : "ramping down at 0.25"))
        << (b.reactions.empty() ? "" : b.reactions.back().what);
  }
}

TEST(SimCia402, AFaultShowsItsErrorCodeUntilReset) {
  Bench b;
  b.configure();
  b.d.inject({FaultKind::drive_fault, 1, 0.0});
  b.step(0.001);
  EXPECT_EQ(b.read(1, {0x603F, 0}), 0x2310u);
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x4F, 0x08u) << "fault";
  EXPECT_EQ(b.write_abort(1, {0x6040, 0}, 0x80, 2), 0u) << "fault reset, by SDO";
  EXPECT_EQ(b.read(1, {0x603F, 0}), 0u);
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x4F, 0x40u) << "switch on disabled";
}

}  // namespace
TEST(SimCia402, HomingOnTheCurrentPositionMakesItTheHomeOffsetAndMovesNothing) {
  Bench b;
  EXPECT_EQ(b.write_abort(1, {0x6060, 0}, 6, 1), 0u);
  EXPECT_EQ(b.read(1, {0x6061, 0}), 6u);
  EXPECT_EQ(b.write_abort(1, {0x607C, 0}, 1234, 4), 0u);
  for (const std::uint32_t cw : {0x06u, 0x07u, 0x0Fu})
    EXPECT_EQ(b.write_abort(1, {0x6040, 0}, cw, 2), 0u);
  ASSERT_EQ(b.read(1, {0x6041, 0}) & 0x006F, 0x0027u) << "operation enabled";
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x1000, 0u) << "not homed yet";
  const double leg_before = b.d.leg_displacement_m(0);
  EXPECT_EQ(b.write_abort(1, {0x6040, 0}, 0x1F, 2), 0u) << "bit 4: homing start";
  EXPECT_EQ(b.read(1, {0x6041, 0}) & 0x1400, 0x1400u) << "homing attained, target reached";
  EXPECT_EQ(static_cast<std::int32_t>(b.read(1, {0x6064, 0})), 1234) << "position = home offset";
  EXPECT_EQ(b.d.leg_displacement_m(0), leg_before) << "nothing moved";
}

}  // namespace ankle::sim
