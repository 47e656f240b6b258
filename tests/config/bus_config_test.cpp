// The configuration's bus description ([[bus.node]], docs/can.md): the printed default is the
// simulated device exactly, and a description wrong in any one key is refused whole, naming the
// file, line, column and key.
#include <gtest/gtest.h>

#include <string>

#include "ankle/config/daemon_config.hpp"
#include "ankle/config/geometry_toml.hpp"

namespace ankle::config {
namespace {

/// The printed default with `from` replaced by `to` in the `node`-th [[bus.node]] table.
std::string spoiled(std::size_t node, const std::string& from, const std::string& to) {
  std::string text = default_daemon_config_toml();
  std::size_t at = 0;
  for (std::size_t i = 0; i <= node; ++i)
    at = text.find("\n[[bus.node]]\n", at + 1);
  const std::size_t hit = text.find(from, at);
  EXPECT_NE(hit, std::string::npos) << from;
  if (hit != std::string::npos) text.replace(hit, from.size(), to);
  return text;
}

std::string refusal(const std::string& text) {
  try {
    (void)parse_daemon_config(text, "ankled.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(BusConfig, ThePrintedDefaultIsTheSimulatedDevice) {
  const canopen::BusDescription printed = parse_daemon_config(default_daemon_config_toml()).bus;
  const canopen::BusDescription sim = canopen::BusDescription::simulated();
  for (std::size_t i = 0; i < 3; ++i) {
    const canopen::DriveDescription &a = printed.legs[i], &b = sim.legs[i];
    EXPECT_EQ(a.node, b.node);
    EXPECT_EQ(a.eds_file, b.eds_file);
    EXPECT_EQ(a.dcf_file, b.dcf_file);
    EXPECT_EQ(a.identity.vendor_id, b.identity.vendor_id);
    EXPECT_EQ(a.identity.product_code, b.identity.product_code);
    EXPECT_EQ(a.identity.revision_min, b.identity.revision_min);
    EXPECT_EQ(a.identity.revision_max, b.identity.revision_max);
    EXPECT_DOUBLE_EQ(a.units.increments_per_m, b.units.increments_per_m);
    EXPECT_DOUBLE_EQ(a.units.velocity_increments_per_m_s, b.units.velocity_increments_per_m_s);
    EXPECT_EQ(a.units.inverted, b.units.inverted);
    EXPECT_EQ(a.absolute_encoder, b.absolute_encoder);
    EXPECT_EQ(a.force.node, b.force.node);
    EXPECT_EQ(a.force.tpdo, b.force.tpdo);
    EXPECT_EQ(a.force.object, b.force.object);
    EXPECT_EQ(a.force.type, b.force.type);
    EXPECT_DOUBLE_EQ(a.force.newton_per_unit, b.force.newton_per_unit);
    ASSERT_TRUE(a.effort.has_value());
    ASSERT_TRUE(b.effort.has_value());
    EXPECT_EQ(a.effort->object, b.effort->object);
    EXPECT_EQ(a.effort->type, b.effort->type);
    EXPECT_DOUBLE_EQ(a.effort->newton_per_unit, b.effort->newton_per_unit);
    EXPECT_EQ(a.homing.method, b.homing.method);
    EXPECT_DOUBLE_EQ(a.homing.switch_speed_m_s, b.homing.switch_speed_m_s);
    EXPECT_DOUBLE_EQ(a.homing.zero_speed_m_s, b.homing.zero_speed_m_s);
    EXPECT_DOUBLE_EQ(a.homing.acceleration_m_s2, b.homing.acceleration_m_s2);
    EXPECT_DOUBLE_EQ(a.homing.offset_m, b.homing.offset_m);
    EXPECT_DOUBLE_EQ(a.homing.timeout_s, b.homing.timeout_s);
    EXPECT_EQ(a.rpdo, b.rpdo);
    EXPECT_EQ(a.tpdo_position, b.tpdo_position);
    EXPECT_EQ(a.tpdo_velocity, b.tpdo_velocity);
  }
  EXPECT_EQ(printed.strap_io.node, sim.strap_io.node);
  EXPECT_EQ(printed.strap_io.identity.product_code, sim.strap_io.identity.product_code);
  EXPECT_EQ(printed.strap_io.rpdo, sim.strap_io.rpdo);
  EXPECT_EQ(printed.strap_io.tpdo, sim.strap_io.tpdo);
  EXPECT_FALSE(printed.force_node.has_value());
  // No [[bus.node]] at all: the same description.
  EXPECT_EQ(parse_daemon_config("").bus.legs[2].node, 3);
}

TEST(BusConfig, EachWrongKeyIsRefusedByName) {
  struct Case {
    std::size_t node;
    std::string from, to, key;
  };
  const Case cases[] = {
      {0, "node_id = 1", "node_id = 0", "bus.node[0].node_id"},
      {1, "node_id = 2", "node_id = 1", "bus.node[1].node_id"},     // used twice
      {3, "node_id = 10", "node_id = 127", "bus.node[3].node_id"},  // the master's
      {2, "node_id = 3", "node_id = 2.5", "bus.node[2].node_id"},
      {2, "role = \"leg3\"", "role = \"leg4\"", "bus.node[2].role"},
      {2, "role = \"leg3\"", "role = \"leg2\"", "bus.node[2].role"},  // leg3 missing, leg2 twice
      {0, "role = \"leg1\"\n", "", "bus.node[0].role"},
      {0, "encoder = \"absolute\"", "encoder = \"optical\"", "bus.node[0].encoder"},
      {0, "encoder = \"absolute\"", "encoder = \"incremental\"", "bus.node[0].homing.method"},
      {0, "vendor_id = 0x00A4C1E0", "vendor_id = -1", "bus.node[0].identity.vendor_id"},
      {0, "product_code = 0x00000192", "product_code = \"x\"", "bus.node[0].identity.product_code"},
      {0, "revision_min = 0x00010000", "revision_min = 0x00020000",
       "bus.node[0].identity.revision_min"},
      {1, "increments_per_mm = 1000.0", "increments_per_mm = 0",
       "bus.node[1].units.increments_per_mm"},
      {1, "velocity_increments_per_mm_s = 1000.0", "velocity_increments_per_mm_s = -5",
       "bus.node[1].units.velocity_increments_per_mm_s"},
      {1, "inverted = false", "inverted = 1", "bus.node[1].units.inverted"},
      {1, "inverted = false", "inverted = false, colour = 1", "bus.node[1].units.colour"},
      {2, "tpdo = 2,", "tpdo = 5,", "bus.node[2].force.tpdo"},
      {2, "index = 0x2100", "index = 0x6041", "bus.node[2].force.index"},
      {2, "subindex = 0", "subindex = 300", "bus.node[2].force.subindex"},
      {2, "type = \"i16\"", "type = \"f32\"", "bus.node[2].force.type"},
      {2, "newton_per_unit = 0.1", "newton_per_unit = 0", "bus.node[2].force.newton_per_unit"},
      {2, "force = { tpdo", "force = { node_id = 40, tpdo", "bus.node[2].force.node_id"},
      {0, "method = 37", "method = 6", "bus.node[0].homing.method"},
      {0, "switch_speed_mm_s = 5.0", "switch_speed_mm_s = 0",
       "bus.node[0].homing.switch_speed_mm_s"},
      {0, "zero_speed_mm_s = 1.0", "zero_speed_mm_s = -1", "bus.node[0].homing.zero_speed_mm_s"},
      {0, "acceleration_mm_s2 = 50.0", "acceleration_mm_s2 = 0",
       "bus.node[0].homing.acceleration_mm_s2"},
      {0, "timeout_s = 30.0", "timeout_s = 0", "bus.node[0].homing.timeout_s"},
      {0, "offset_mm = 0.0", "offset_mm = \"zero\"", "bus.node[0].homing.offset_mm"},
      {0, "rpdo = 1,", "rpdo = 5,", "bus.node[0].pdo.rpdo"},
      {0, "tpdo_position = 1", "tpdo_position = 0", "bus.node[0].pdo.tpdo_position"},
      {0, "tpdo_velocity = 2", "tpdo_velocity = 1", "bus.node[0].pdo.tpdo_velocity"},
      {3, "tpdo = 1 }", "tpdo = 9 }", "bus.node[3].pdo.tpdo"},
      {3, "pdo = {", "encoder = \"absolute\"\npdo = {", "bus.node[3].encoder"},
      {0, "eds = \"ankle-sim-drive.eds\"", "eds = 5", "bus.node[0].eds"},
  };
  for (const Case& c : cases) {
    const std::string why = refusal(spoiled(c.node, c.from, c.to));
    EXPECT_EQ(why.rfind("ankled.toml:", 0), 0u) << c.key << ": " << why;
    EXPECT_NE(why.find(": " + c.key + ": "), std::string::npos) << c.key << ": " << why;
  }
}

TEST(BusConfig, ADescriptionIsWholeOrAbsent) {
  const std::string only_leg1 = "[[bus.node]]\nrole = \"leg1\"\nnode_id = 4\n";
  const std::string why = refusal(only_leg1);
  EXPECT_NE(why.find("bus.node: no node has role \"leg2\""), std::string::npos) << why;
  EXPECT_NE(refusal("[bus]\nnode = 3\n").find("bus.node: expected [[bus.node]] tables"),
            std::string::npos);
  EXPECT_NE(refusal("[bus]\nnodes = []\n").find("bus.nodes: unknown key"), std::string::npos);
}

TEST(BusConfig, AForceNodeAndOtherUnitsAreRead) {
  std::string text = default_daemon_config_toml();
  text += "\n[[bus.node]]\nrole = \"force\"\nnode_id = 20\ndevice_profile = 0x0194\n";
  for (int leg = 0; leg < 3; ++leg) {
    const std::string from = "force = { tpdo = 2, index = 0x2100, subindex = 0";
    const std::string to =
        "force = { node_id = 20, tpdo = 1, index = 0x7130, subindex = " + std::to_string(leg + 1);
    text.replace(text.find(from), from.size(), to);
  }
  text.replace(text.find("increments_per_mm = 1000.0"), 26, "increments_per_mm = 819.2");
  text.replace(text.find("inverted = false"), 16, "inverted = true");
  const canopen::BusDescription d = parse_daemon_config(text).bus;
  ASSERT_TRUE(d.force_node.has_value());
  EXPECT_EQ(d.force_node->node, 20);
  EXPECT_EQ(d.legs[1].force.node, 20);
  EXPECT_EQ(d.legs[2].force.object, (canopen::ObjectAddress{0x7130, 3}));
  EXPECT_DOUBLE_EQ(d.legs[0].units.increments_per_m, 819200.0);
  EXPECT_TRUE(d.legs[0].units.inverted);
  EXPECT_FALSE(d.legs[1].units.inverted);
}

}  // namespace
}  // namespace ankle::config
