// The daemon's configuration: the printed default parses to the built-in defaults, and the
// server's thread counts are read and bounded.
#include "ankle/config/daemon_config.hpp"

#include <gtest/gtest.h>

#include <string>

#include "ankle/config/geometry_toml.hpp"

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
