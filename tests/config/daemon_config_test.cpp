// The daemon's configuration: the printed default parses to the built-in defaults, the
// server's thread counts are read and bounded, and [limits] lands in the device's limits.
#include "ankle/config/daemon_config.hpp"

#include <gtest/gtest.h>

#include <string>

#include "ankle/config/geometry_toml.hpp"
#include "ankle/core/units.hpp"

namespace ankle::config {
namespace {

TEST(DaemonConfig, ThePrintedDefaultParsesToTheBuiltInDefaults) {
  const DaemonConfig printed = parse_daemon_config(default_daemon_config_toml());
  const DaemonConfig built_in;
  EXPECT_EQ(printed.io_threads, built_in.io_threads);
  EXPECT_EQ(printed.io_threads, 1);
  EXPECT_EQ(printed.heavy_workers, built_in.heavy_workers);
  EXPECT_EQ(printed.max_connections, built_in.max_connections);
  EXPECT_EQ(printed.lock_memory, built_in.lock_memory);
  EXPECT_EQ(printed.listen, built_in.listen);
  EXPECT_DOUBLE_EQ(printed.limits.stuck_effort_n, built_in.limits.stuck_effort_n);
}

TEST(DaemonConfig, TheStuckLoadCellsEffortIsADeviceSettingAPatientLeavesAsItIs) {
  // A drive whose effort reading is noisier than the built-in 30 N needs a wider bound, and a
  // patient's limits (which can only lower the others) leave it as the device's.
  const DaemonConfig c = parse_daemon_config("[safety]\nstuck_effort_n = 45\n");
  EXPECT_DOUBLE_EQ(c.limits.stuck_effort_n, 45.0);
  safety::SafetyLimits patient;
  patient.stuck_effort_n = 10.0;
  EXPECT_DOUBLE_EQ(c.limits.narrowed_by(patient).stuck_effort_n, 45.0);
  for (const char* bad : {"0", "1", "5000", "\"wide\""}) {
    try {
      (void)parse_daemon_config(std::string("[safety]\nstuck_effort_n = ") + bad + "\n");
      ADD_FAILURE() << "stuck_effort_n = " << bad << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("safety.stuck_effort_n"), std::string::npos) << e.what();
    }
  }
}

TEST(DaemonConfig, TheLimitsTablesRomAndStrokeAreTheDeviceLimits) {
  // [limits] fills the device's limits, their one owner; [safety] the rest of them, beside.
  const DaemonConfig c = parse_daemon_config(
      "[safety]\nforce_n = 250\n[limits]\nstroke_max_mm = 90\n[limits.rom_deg]\n"
      "plantarflexion = 25\n");
  EXPECT_NEAR(c.limits.stroke.max_m, 0.090, 1e-15);
  EXPECT_NEAR(c.limits.stroke.min_m, -0.100, 1e-15);
  EXPECT_NEAR(c.limits.rom.plantarflexion_rad, core::deg_to_rad(25.0), 1e-15);
  EXPECT_NEAR(c.limits.rom.dorsiflexion_rad, core::default_rom_limits().dorsiflexion_rad, 1e-15);
  EXPECT_DOUBLE_EQ(c.limits.force_n, 250.0);
}

TEST(DaemonConfig, IoThreadsAreReadAndBounded) {
  EXPECT_EQ(parse_daemon_config("[server]\nio_threads = 2\n").io_threads, 2);
  for (const char* bad : {"0", "17", "1.5", "\"two\""}) {
    try {
      (void)parse_daemon_config(std::string("[server]\nio_threads = ") + bad + "\n", "ankled.toml");
      ADD_FAILURE() << "io_threads = " << bad << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("server.io_threads"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace ankle::config

namespace ankle::config {
namespace {

TEST(DaemonConfig, TheSimulatedPatientsEffortAndTheDrivesStiffnessAreRead) {
  const DaemonConfig c = parse_daemon_config(
      "[device.sim_patient]\ndrive_stiffness_n_mm = 250\nmax_leg_force_n = 200\nrest_s = 2.5\n"
      "[device.sim_patient.inversion_eversion]\nkind = \"contractions\"\ntorque_nm = -12.5\n"
      "on_s = 2\noff_s = 3\nper_direction = 2\n");
  EXPECT_EQ(c.sim_drive_stiffness_n_mm, 250.0);
  EXPECT_EQ(c.sim_max_leg_force_n, 200.0);
  EXPECT_EQ(c.sim_effort_rest_s, 2.5);
  EXPECT_EQ(parse_daemon_config("").sim_effort_rest_s, 0.0);
  EXPECT_EQ(c.sim_effort[0].kind, sim::EffortKind::none);
  EXPECT_EQ(c.sim_effort[1].kind, sim::EffortKind::contractions);
  EXPECT_EQ(c.sim_effort[1].torque_nm, -12.5);
  EXPECT_EQ(c.sim_effort[1].per_direction, 2);
  EXPECT_FALSE(parse_daemon_config("").sim_drive_stiffness_n_mm.has_value());
  auto refused = [](const std::string& text) -> std::string {
    try {
      (void)parse_daemon_config(text, "ankled.toml");
      return "accepted";
    } catch (const ConfigError& e) {
      return e.what();
    }
  };
  const std::string kind = refused("[device.sim_patient.adduction_abduction]\nkind = \"shove\"\n");
  EXPECT_NE(kind.find("device.sim_patient.adduction_abduction.kind"), std::string::npos) << kind;
  const std::string torque =
      refused("[device.sim_patient.plantarflexion_dorsiflexion]\ntorque_nm = 400\n");
  EXPECT_NE(torque.find("torque_nm"), std::string::npos) << torque;
  const std::string rest = refused("[device.sim_patient]\nrest_s = 61\n");
  EXPECT_NE(rest.find("device.sim_patient.rest_s"), std::string::npos) << rest;
  const std::string unknown = refused("[device.sim_patient]\nstiffness = 3\n");
  EXPECT_NE(unknown.find("stiffness"), std::string::npos) << unknown;
}

}  // namespace
}  // namespace ankle::config
