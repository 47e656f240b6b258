// `ankle-sim --omit-node` (tools/ankle_sim): the process leaves the named nodes to another
// CANopen stack on the same bus, and refuses a node it does not have. `ankle-sim --write-dcf`:
// one DCF per node, each read back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "ankle/can/transport.hpp"
#include "ankle/canopen/eds.hpp"
#include "ankle/canopen/sdo_client.hpp"
#include "support/process.hpp"

namespace ankle {
namespace {

using namespace std::chrono_literals;

TEST(AnkleSimProcess, OmitNodeLeavesThatNodeToAnotherStack) {
  const std::string uri = "udp:127.0.0.1:" + std::to_string(56000 + ::getpid() % 1000 * 8);
  test::ChildProcess sim(
      ANKLE_SIM_BIN, {"--bus", uri, "--omit-node", "2", "--omit-node", "10", "--rt-priority", "0"});
  std::this_thread::sleep_for(300ms);  // let it bind its slot
  auto bus = can::open_transport(uri);
  canopen::SdoClient sdo(*bus, {100ms, 1});
  std::vector<std::uint8_t> type;
  for (const std::uint8_t node : {1, 3}) {
    EXPECT_FALSE(sdo.upload(node, {0x1000, 0}, type)) << int(node);
    EXPECT_EQ(type.size(), 4u);
  }
  for (const std::uint8_t node : {2, 10})
    EXPECT_EQ(sdo.upload(node, {0x1000, 0}, type), canopen::SdoAbort::timeout) << int(node);
  EXPECT_EQ(sim.terminate(), 0);
}

TEST(AnkleSimProcess, OmitNodeRefusesANodeItDoesNotHave) {
  const test::ProcessResult r = test::run_process(ANKLE_SIM_BIN, {"--omit-node", "4"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--omit-node"), std::string::npos) << r.err;
}

TEST(AnkleSimProcess, WriteDcfWritesEachNodesConfigurationAfterTheBoot) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ankle-dcf-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const test::ProcessResult r = test::run_process(ANKLE_SIM_BIN, {"--write-dcf", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const int node : {1, 2, 3, 10}) {
    const auto path = dir / ("ankle-sim-node-" + std::to_string(node) + ".dcf");
    EXPECT_NE(r.out.find(path.string()), std::string::npos) << r.out;
    const canopen::Eds dcf = canopen::load_eds(path);
    EXPECT_EQ(dcf.node_id, node);
    const canopen::EdsEntry* heartbeat = dcf.find({0x1017, 0});
    ASSERT_NE(heartbeat, nullptr);
    EXPECT_EQ(heartbeat->parameter_value, "0x0064") << path;  // the master's default 100 ms
  }
  std::filesystem::remove_all(dir);
}

TEST(AnkleSimProcess, WriteDcfRefusesANodeLeftOut) {
  const test::ProcessResult r =
      test::run_process(ANKLE_SIM_BIN, {"--write-dcf", "/tmp/x", "--omit-node", "2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--write-dcf"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ankle
