// The bus description in the master (docs/can.md, "Bringing up a drive from its EDS"): a node
// whose identity is not the description's is refused by name at boot, a description that
// cannot be used is refused before anything is sent, and a drive in other units and polarity
// (4096 increments per revolution on a 5 mm lead, mounted the other way round) is read and
// driven in metres as the default one is.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "ankle/canopen/bus_description.hpp"
#include "ankle/canopen/master.hpp"
#include "canopen_robot.hpp"
#include "support/master_config.hpp"

namespace ankle {
namespace {

canopen::BootError boot_error(canopen::MasterConfig config) {
  config.boot_timeout = 300ms;
  Robot robot(unique_bus("inproc"), config);
  try {
    robot.boot();
  } catch (const canopen::BootError& e) {
    return e;
  }
  ADD_FAILURE() << "the boot was not refused";
  return canopen::BootError(0, "", "", "");
}

TEST(BusDescriptionBoot, ANodeWithAnotherIdentityIsRefusedByName) {
  canopen::MasterConfig product = test::master_config();
  product.bus.legs[1].identity.product_code = 0x00000193;
  canopen::BootError e = boot_error(product);
  EXPECT_EQ(e.node(), 2);
  EXPECT_EQ(e.step(), "identity");
  EXPECT_EQ(e.object(), "0x1018:02");
  EXPECT_NE(std::string(e.what()).find("product code 0x00000192"), std::string::npos) << e.what();

  canopen::MasterConfig vendor = test::master_config();
  vendor.bus.legs[0].identity.vendor_id = 0x12345678;
  e = boot_error(vendor);
  EXPECT_EQ(e.node(), 1);
  EXPECT_EQ(e.object(), "0x1018:01");

  canopen::MasterConfig revision = test::master_config();  // the simulator is revision 0x00010000
  revision.bus.strap_io.identity.revision_min = 0x00020000;
  revision.bus.strap_io.identity.revision_max = 0x0002FFFF;
  e = boot_error(revision);
  EXPECT_EQ(e.node(), 10);
  EXPECT_EQ(e.object(), "0x1018:03");
  EXPECT_NE(std::string(e.what()).find("0x00020000..0x0002FFFF"), std::string::npos) << e.what();
}

TEST(BusDescriptionBoot, AnUnusableDescriptionIsRefusedBeforeAnythingIsSent) {
  auto bus = can::open_transport("inproc:bus-description-refused");
  auto probe = can::open_transport("inproc:bus-description-refused");
  canopen::MasterConfig config = test::master_config();
  config.bus.legs[2].node = config.bus.legs[0].node;
  try {
    canopen::Master master(*bus, config);
    FAIL() << "a node id used twice was accepted";
  } catch (const canopen::BusDescriptionError& e) {
    EXPECT_EQ(e.role(), canopen::NodeRole::leg3);
    EXPECT_EQ(e.key(), "node_id");
  }
  can::Frame f;
  EXPECT_EQ(probe->receive(f, std::chrono::microseconds(0)), can::TransportError::timeout);
}

TEST(BusDescriptionValidate, EachWrongValueIsNamed) {
  struct Case {
    const char* key;
    void (*spoil)(canopen::BusDescription&);
  };
  const Case cases[] = {
      {"node_id", [](canopen::BusDescription& d) { d.legs[0].node = 0; }},
      {"node_id", [](canopen::BusDescription& d) { d.strap_io.node = 127; }},
      {"units.increments_per_mm",
       [](canopen::BusDescription& d) { d.legs[0].units.increments_per_m = 0; }},
      {"units.velocity_increments_per_mm_s",
       [](canopen::BusDescription& d) {
         d.legs[0].units.velocity_increments_per_m_s = std::numeric_limits<double>::quiet_NaN();
       }},
      {"pdo.rpdo", [](canopen::BusDescription& d) { d.legs[0].rpdo = 5; }},
      {"pdo.tpdo_position", [](canopen::BusDescription& d) { d.legs[0].tpdo_position = 0; }},
      {"pdo.tpdo_velocity", [](canopen::BusDescription& d) { d.legs[0].tpdo_velocity = 1; }},
      {"force.tpdo", [](canopen::BusDescription& d) { d.legs[0].force.tpdo = 9; }},
      {"force.index",
       [](canopen::BusDescription& d) {
         d.legs[0].force.object = {0x6064, 0};
       }},
      {"force.newton_per_unit",
       [](canopen::BusDescription& d) { d.legs[0].force.newton_per_unit = 0; }},
      {"force.node_id", [](canopen::BusDescription& d) { d.legs[0].force.node = 40; }},
      {"homing.method", [](canopen::BusDescription& d) { d.legs[0].homing.method = 4; }},
      {"homing.method", [](canopen::BusDescription& d) { d.legs[0].absolute_encoder = false; }},
      {"homing.switch_speed_mm_s",
       [](canopen::BusDescription& d) { d.legs[0].homing.switch_speed_m_s = 0; }},
      {"homing.zero_speed_mm_s",
       [](canopen::BusDescription& d) { d.legs[0].homing.zero_speed_m_s = -1; }},
      {"homing.acceleration_mm_s2",
       [](canopen::BusDescription& d) { d.legs[0].homing.acceleration_m_s2 = 0; }},
      {"homing.offset_mm",
       [](canopen::BusDescription& d) {
         d.legs[0].homing.offset_m = std::numeric_limits<double>::infinity();
       }},
      {"homing.timeout_s", [](canopen::BusDescription& d) { d.legs[0].homing.timeout_s = 0; }},
      {"identity.revision_min",
       [](canopen::BusDescription& d) { d.legs[0].identity.revision_min = 0x00020000; }},
      {"role", [](canopen::BusDescription& d) { d.force_node.emplace().node = 20; }},
      {"effort.index",
       [](canopen::BusDescription& d) {
         d.legs[1].effort->object = {0x606C, 0};
       }},
      {"effort.newton_per_unit",
       [](canopen::BusDescription& d) { d.legs[2].effort->newton_per_unit = 0.0; }},
  };
  for (const Case& c : cases) {
    canopen::BusDescription d = canopen::BusDescription::simulated();
    c.spoil(d);
    try {
      canopen::validate(d);
      ADD_FAILURE() << c.key << ": accepted";
    } catch (const canopen::BusDescriptionError& e) {
      EXPECT_EQ(e.key(), c.key) << e.what();
    }
  }
  EXPECT_NO_THROW(canopen::validate(canopen::BusDescription::simulated()));
}

TEST(BusDescriptionEffort, TheLegsWhoseDriveReportsNoEffortAreNamed) {
  // The boot's log and the refusal of active programs name them (docs/safety.md).
  canopen::BusDescription d = canopen::BusDescription::simulated();
  EXPECT_EQ(canopen::legs_without_effort(d), "");
  d.legs[1].effort.reset();
  EXPECT_EQ(canopen::legs_without_effort(d), "leg2");
  d.legs[2].effort.reset();
  EXPECT_EQ(canopen::legs_without_effort(d), "leg2,leg3");
  EXPECT_NO_THROW(canopen::validate(d)) << "a drive without it is a description still";
}

TEST(BusDescriptionUnits, ADriveInIncrementsMountedTheOtherWayRoundIsReadAndDrivenInMetres) {
  // 4096 increments per revolution of a 5 mm lead screw; a positive increment shortens the leg.
  canopen::DriveUnits units;
  units.increments_per_m = 4096 / 0.005;
  units.velocity_increments_per_m_s = 4096 / 0.005;
  units.inverted = true;
  canopen::MasterConfig config = test::master_config();
  sim::SimConfig sim_config;
  for (auto& leg : config.bus.legs)
    leg.units = units;
  sim::describe(sim_config, config.bus);
  Robot robot(unique_bus("inproc"), config, sim_config);
  robot.boot();
  canopen::Master& m = robot.master();
  const double target_m[3] = {0.010, -0.004, 0.0};
  robot.run(50);
  // Ramped over 0.5 s, then held 1 s: the servo settles on the target.
  robot.run(750, [&](int i, int k) {
    const double m_now = target_m[i] * std::min(k, 250) / 250.0;
    return static_cast<std::int32_t>(std::lround(m_now / m.drive(i).scale.m_per_increment));
  });
  ASSERT_TRUE(robot.all_enabled());
  double sim_m[3] = {};
  robot.sim().inspect([&](const sim::SimDevice& d) {
    for (int i = 0; i < 3; ++i)
      sim_m[i] = d.leg_displacement_m(i);
  });
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m.drive(i).position_m(), target_m[i], 1e-4) << "leg " << i + 1;
    EXPECT_NEAR(sim_m[i], target_m[i], 1e-4) << "leg " << i + 1 << ": the mechanism's length";
  }
  // The wire carries the other sign and the drive's own increments.
  EXPECT_NEAR(m.drive(0).position_increments, -0.010 * 4096 / 0.005, 1e-4 * 4096 / 0.005);
  EXPECT_LT(m.drive(0).scale.m_per_increment, 0.0);
}

}  // namespace
}  // namespace ankle

namespace ankle {
namespace {

TEST(BusDescriptionForce, TheLegsForcesAreReadFromASeparateMeasuringNode) {
  canopen::MasterConfig config = test::master_config();
  config.bus.force_node.emplace().node = 40;
  for (int leg = 0; leg < 3; ++leg) {
    canopen::ForceInput& f = config.bus.legs[static_cast<std::size_t>(leg)].force;
    f.node = 40;
    f.tpdo = 1;
    f.object = {0x7130, static_cast<std::uint8_t>(leg + 1)};
  }
  sim::SimConfig sim_config;
  sim::describe(sim_config, config.bus);
  Robot robot(unique_bus("inproc"), config, sim_config);
  robot.boot();
  EXPECT_EQ(robot.master().slot_count(), 5);
  EXPECT_EQ(robot.master().node_of(4), 40);
  robot.run(100);
  double truth_n[3] = {};
  robot.sim().inspect([&](const sim::SimDevice& d) {
    for (int i = 0; i < 3; ++i)
      truth_n[i] = d.leg_force_n(i);
  });
  for (int i = 0; i < 3; ++i) {
    const canopen::DriveFeedback& fb = robot.master().drive(i);
    EXPECT_GE(fb.force_count, 90u) << "leg " << i + 1;
    // The last cycle's answer may still be on its way on a loaded machine (the sanitizer's
    // build on CI's run missed it once): one, never more in a row.
    EXPECT_LE(fb.force_missed_cycles, 1u) << "leg " << i + 1;
    EXPECT_NEAR(fb.force_n(), truth_n[i], 1.0) << "leg " << i + 1;
  }
  // The drives' own TPDO2 carries the velocity and the effort, not the force: no length fault.
  EXPECT_EQ(robot.find(EventKind::pdo_length), nullptr);
}

}  // namespace
}  // namespace ankle
