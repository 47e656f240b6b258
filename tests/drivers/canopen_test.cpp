// The CANopen master against the simulated device over the in-process and UDP buses: boot to
// operation enabled, SDO transfers and aborts, PDO round trip, SYNC rate, heartbeat loss,
// EMCY, every injectable fault reaching the master, boot errors, bus-load refusal.
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "ankle/can/bus_load.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/master.hpp"
#include "ankle/canopen/sdo.hpp"
#include "ankle/sim/sim_runner.hpp"

namespace ankle {
namespace {

using namespace std::chrono_literals;
using canopen::EventKind;
using canopen::MasterEvent;
using canopen::PowerState;
using Clock = std::chrono::steady_clock;

double seconds_now() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

std::string unique_bus(const char* scheme, int offset = 0) {
  static int counter = 0;
  if (std::string(scheme) == "udp")
    return "udp:127.0.0.1:" +
           std::to_string(30000 + (::getpid() % 1000) * 24 + 8 * (counter++ % 3) + offset);
  return "inproc:canopen-test-" + std::to_string(counter++);
}

// A booted robot: the simulator on one endpoint, the master on another, and a 500 Hz cycle.
class Robot {
 public:
  explicit Robot(const std::string& uri, canopen::MasterConfig config = {},
                 sim::SimConfig sim_config = {})
      : sim_bus_(can::open_transport(uri)),
        master_bus_(can::open_transport(uri)),
        runner_(std::make_unique<sim::SimDevice>(std::move(sim_config)), std::move(sim_bus_)),
        master_(*master_bus_, config) {}

  canopen::Master& master() { return master_; }
  sim::SimRunner& sim() { return runner_; }
  can::Transport& bus() { return *master_bus_; }
  double started_s() const { return started_s_; }

  void boot() {
    master_.boot();
    started_s_ = seconds_now();
  }

  /// Runs `cycles` cycles at 500 Hz; drives are led to operation enabled and then follow
  /// `target_um(i, k)`; every event is collected.
  template <typename Target>
  void run(int cycles, Target target_um) {
    auto next = Clock::now();
    for (int k = 0; k < cycles; ++k) {
      master_.poll(seconds_now());
      MasterEvent e;
      while (master_.pop_event(e))
        events.push_back(e);
      for (int i = 0; i < canopen::kDriveCount; ++i) {
        const auto& fb = master_.drive(i);
        const PowerState s = canopen::decode_statusword(fb.statusword);
        controlword_[i] = canopen::controlword_towards_enabled(s, controlword_[i]);
        // Until enabled the target follows the actual position: no jump on enable.
        const std::int32_t t =
            s == PowerState::operation_enabled ? target_um(i, k) : fb.position_um;
        master_.set_drive_command(i, controlword_[i], t);
      }
      master_.send_cycle();
      next += 2ms;
      std::this_thread::sleep_until(next);
    }
  }
  void run(int cycles) {
    run(cycles, [this](int i, int) { return master_.drive(i).position_um; });
  }

  bool all_enabled() const {
    for (int i = 0; i < canopen::kDriveCount; ++i)
      if (canopen::decode_statusword(master_.drive(i).statusword) != PowerState::operation_enabled)
        return false;
    return true;
  }

  const MasterEvent* find(EventKind kind, std::uint8_t node = 0) const {
    for (const auto& e : events)
      if (e.kind == kind && (node == 0 || e.node == node)) return &e;
    return nullptr;
  }

  std::vector<MasterEvent> events;

 private:
  std::unique_ptr<can::Transport> sim_bus_;
  std::unique_ptr<can::Transport> master_bus_;
  sim::SimRunner runner_;
  canopen::Master master_;
  std::array<std::uint16_t, canopen::kDriveCount> controlword_{};
  double started_s_ = 0.0;
};

class OverBothBuses : public ::testing::TestWithParam<const char*> {};
INSTANTIATE_TEST_SUITE_P(Transports, OverBothBuses, ::testing::Values("inproc", "udp"));

TEST_P(OverBothBuses, BootsAllFourNodesToOperationEnabled) {
  Robot robot(unique_bus(GetParam()));
  robot.boot();
  robot.run(100);
  EXPECT_TRUE(robot.all_enabled());
  for (int i = 0; i < 3; ++i)
    EXPECT_GT(robot.master().drive(i).tpdo2_count, 50u) << i;
  EXPECT_GT(robot.master().io().count, 50u);
  EXPECT_TRUE(robot.master().io().strap_closed);
  EXPECT_FALSE(robot.master().io().stop_pressed);
  EXPECT_EQ(robot.find(EventKind::heartbeat_lost), nullptr);
  EXPECT_EQ(robot.find(EventKind::boot_up), nullptr);  // boots during boot() are expected
}

TEST_P(OverBothBuses, PdoRoundTripMovesTheDriveAndReportsIt) {
  Robot robot(unique_bus(GetParam()));
  robot.boot();
  robot.run(50);
  ASSERT_TRUE(robot.all_enabled());
  // Ramp leg 1 to +10 mm over 0.5 s, then hold 1 s; the servo settles on the target.
  robot.run(750, [](int i, int k) { return i == 0 ? std::min(k, 250) * 40 : 0; });
  EXPECT_NEAR(robot.master().drive(0).position_um, 10000, 100);
  EXPECT_NEAR(robot.master().drive(1).position_um, 0, 100);
  robot.sim().inspect([](const sim::SimDevice& d) {
    EXPECT_NEAR(d.leg_displacement_m(0), 0.010, 1e-4);
    EXPECT_GT(std::abs(d.pose().norm()), 0.01);  // the platform turned
  });
  // The load cells see the patient: a displaced pose gives a force, within typical values.
  EXPECT_GT(std::abs(robot.master().drive(0).force_decinewton), 10);
  EXPECT_LT(std::abs(robot.master().drive(0).force_decinewton), 1500);
}

TEST_P(OverBothBuses, SdoSegmentedTransfersAndAborts) {
  Robot robot(unique_bus(GetParam()));
  robot.boot();
  canopen::SdoClient sdo(robot.bus());
  std::vector<std::uint8_t> name;
  ASSERT_FALSE(sdo.upload(2, {0x1008, 0}, name));  // 17 bytes: segmented upload
  EXPECT_EQ(std::string(name.begin(), name.end()), "ankle-sim drive 2");
  std::vector<std::uint8_t> blob(23);
  for (std::size_t i = 0; i < blob.size(); ++i)
    blob[i] = static_cast<std::uint8_t>(i * 7);
  ASSERT_FALSE(sdo.download(1, {0x2F00, 0}, blob));  // segmented download
  std::vector<std::uint8_t> back;
  ASSERT_FALSE(sdo.upload(1, {0x2F00, 0}, back));
  EXPECT_EQ(back, blob);
  EXPECT_EQ(sdo.upload(1, {0x7777, 0}, back), canopen::SdoAbort::no_object);
  EXPECT_EQ(sdo.upload(1, {0x1018, 9}, back), canopen::SdoAbort::no_subindex);
  const std::uint8_t two[] = {1, 2};
  EXPECT_EQ(sdo.download(1, {0x6041, 0}, two), canopen::SdoAbort::read_only);
  EXPECT_EQ(sdo.download(1, {0x1017, 0}, std::span<const std::uint8_t>(two, 1)),
            canopen::SdoAbort::length_mismatch);
  const std::uint8_t bad_map[] = {0x10, 0x00, 0x77, 0x77};  // map 0x7777:00, 16 bits
  EXPECT_EQ(sdo.download(1, {0x1600, 1}, bad_map), canopen::SdoAbort::cannot_map);
  try {
    (void)sdo.read<std::uint32_t>(3, {0x6FFF, 2});
    FAIL();
  } catch (const canopen::SdoError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("node 3: SDO upload 0x6FFF:02: object does not exist", 0),
              0u)
        << e.what();
    EXPECT_EQ(e.node(), 3);
    EXPECT_EQ(e.code().value(), 0x06020000);
  }
}

TEST(CanopenSdo, SilentNodeTimesOutAfterRetries) {
  Robot robot(unique_bus("inproc"));
  canopen::SdoClient sdo(robot.bus(), {20ms, 2});
  std::vector<std::uint8_t> out;
  const auto t0 = Clock::now();
  EXPECT_EQ(sdo.upload(42, {0x1000, 0}, out), canopen::SdoAbort::timeout);
  EXPECT_GE(Clock::now() - t0, 60ms);  // three attempts of 20 ms
}

// A request that timed out may still be answered, late, while the client waits for the next
// one (a starved node on a loaded machine): that answer names its own object and is skipped.
TEST(CanopenSdo, ALateAnswerToAnEarlierRequestIsSkipped) {
  const std::string uri = unique_bus("inproc");
  auto client_bus = can::open_transport(uri);
  auto node_bus = can::open_transport(uri);
  ASSERT_FALSE(node_bus->send(canopen::sdo_download_initiate_ok(5, {0x1029, 1})));  // the late one
  ASSERT_FALSE(node_bus->send(canopen::sdo_download_initiate_ok(5, {0x6007, 0})));
  canopen::SdoClient sdo(*client_bus, {50ms, 0});
  const std::uint8_t three[] = {3, 0};
  EXPECT_EQ(sdo.download(5, {0x6007, 0}, three), std::error_code{});
  // An abort for another object is skipped too; the one for this object counts.
  ASSERT_FALSE(node_bus->send(canopen::sdo_abort(0x585, {0x605A, 0}, 0x06090030)));
  ASSERT_FALSE(node_bus->send(canopen::sdo_abort(0x585, {0x6007, 0}, 0x06020000)));
  EXPECT_EQ(sdo.download(5, {0x6007, 0}, three), canopen::SdoAbort::no_object);
}

TEST(CanopenSync, GoesOutAtTheConfiguredRate) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  std::uint64_t before = 0, after = 0;
  robot.sim().inspect([&](const sim::SimDevice& d) { before = d.sync_count(); });
  const auto t0 = Clock::now();
  robot.run(500);
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  // The simulator runs in its own thread: the last frame may still be on its way to it.
  for (int k = 0; k < 50 && after - before < 500u; ++k) {
    robot.sim().inspect([&](const sim::SimDevice& d) { after = d.sync_count(); });
    if (after - before < 500u) std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(after - before, 500u);  // every SYNC reached the device, none twice
  EXPECT_NEAR(elapsed, 1.0, 0.15);  // 500 of them in one second: 500 Hz
}

TEST(CanopenBoot, NamesTheNodeAndStepThatFailed) {
  canopen::MasterConfig missing;
  missing.drive_nodes = {1, 2, 4};  // there is no node 4
  missing.boot_timeout = 300ms;
  Robot robot(unique_bus("inproc"), missing);
  try {
    robot.boot();
    FAIL();
  } catch (const canopen::BootError& e) {
    EXPECT_EQ(e.node(), 4);
    EXPECT_EQ(e.step(), "boot-up");
  }
  canopen::MasterConfig swapped;
  swapped.drive_nodes = {1, 2, 10};  // the I/O node is not a CiA 402 drive
  swapped.io_node = 3;
  Robot wrong(unique_bus("inproc"), swapped);
  try {
    wrong.boot();
    FAIL();
  } catch (const canopen::BootError& e) {
    EXPECT_EQ(e.node(), 10);
    EXPECT_EQ(e.step(), "identify");
    EXPECT_EQ(e.object(), "0x1000:00");
  }
}

TEST(CanopenBoot, ConfiguresEveryNodesWatchOnTheMaster) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  canopen::SdoClient sdo(robot.bus());
  for (const std::uint8_t node : {1, 2, 3, 10}) {
    SCOPED_TRACE(static_cast<int>(node));
    EXPECT_EQ(sdo.read<std::uint32_t>(node, {0x1016, 1}), 0x007F0096u) << "node 0x7F, 150 ms";
    EXPECT_EQ(sdo.read<std::uint8_t>(node, {0x1029, 1}), 0u) << "error: pre-operational";
    EXPECT_EQ(sdo.read<std::uint16_t>(node, {0x1017, 0}), 100u);
  }
  for (const std::uint8_t node : {1, 2, 3}) {
    EXPECT_EQ(sdo.read<std::int16_t>(node, {0x6007, 0}), 3) << "abort connection: quick stop";
    EXPECT_EQ(sdo.read<std::int16_t>(node, {0x605A, 0}), 2) << "quick stop: to disabled";
  }
  EXPECT_EQ(sdo.read<std::uint8_t>(10, {0x6206, 1}), 1u) << "buckle output takes its error value";
  EXPECT_EQ(sdo.read<std::uint8_t>(10, {0x6207, 1}), 0u) << "which is released";
  EXPECT_EQ(robot.find(EventKind::logged_error), nullptr) << "fresh nodes report nothing old";
}

TEST(CanopenBoot, ANodeThatRefusesAnObjectFailsTheBootNamingNodeObjectAndAbortCode) {
  struct Case {
    std::uint8_t node;
    canopen::ObjectAddress address;
    std::uint32_t abort_code;
    const char* step;
  };
  for (const Case& c : {Case{2, {0x6007, 0}, 0x06090030, "loss-reaction"},
                        Case{3, {0x605A, 0}, 0x06020000, "loss-reaction"},
                        Case{10, {0x6206, 1}, 0x06090011, "error-outputs"},
                        Case{10, {0x6207, 1}, 0x06090030, "error-outputs"},
                        Case{1, {0x1016, 1}, 0x06040047, "master-heartbeat"},
                        Case{10, {0x1029, 1}, 0x06020000, "error-behaviour"}}) {
    SCOPED_TRACE(canopen::to_string(c.address));
    sim::SimConfig refusing;
    refusing.refused_writes.push_back({c.node, c.address, c.abort_code});
    Robot robot(unique_bus("inproc"), {}, refusing);
    try {
      robot.boot();
      ADD_FAILURE() << "booted";
    } catch (const canopen::BootError& e) {
      EXPECT_EQ(e.node(), c.node);
      EXPECT_EQ(e.step(), c.step);
      ASSERT_TRUE(e.address().has_value());
      EXPECT_EQ(*e.address(), c.address);
      EXPECT_EQ(e.object(), canopen::to_string(c.address));
      EXPECT_EQ(e.abort_code(), c.abort_code);
      char abort[32];
      std::snprintf(abort, sizeof abort, "(abort 0x%08X)", c.abort_code);
      const std::string what = e.what();
      EXPECT_NE(what.find("node " + std::to_string(c.node) + ": boot step '" + c.step +
                          "' (object " + canopen::to_string(c.address) + ")"),
                std::string::npos)
          << what;
      EXPECT_NE(what.find(abort), std::string::npos) << what;
    }
  }
}

TEST(CanopenMaster, ProducesItsHeartbeatEvery50msFromItsCycle) {
  const std::string uri = unique_bus("inproc");
  Robot robot(uri);
  robot.boot();
  auto listener = can::open_transport(uri);  // a third node on the bus, as candump
  robot.run(250);                            // 0.5 s of 2 ms cycles (fits its queue)
  std::size_t seen = 0;
  can::Frame f;
  while (!listener->receive(f, 0us))
    if (f.id == 0x77F) {
      EXPECT_EQ(f.dlc, 1);
      EXPECT_EQ(f.data[0], 0x05) << "operational";
      ++seen;
    }
  EXPECT_EQ(robot.master().heartbeats_sent(), seen);
  EXPECT_NEAR(static_cast<double>(seen), 10.0, 1.0);
  // Poll without cycling: no heartbeat is due before 50 ms have passed.
  const auto sent = robot.master().heartbeats_sent();
  robot.master().poll(seconds_now());
  robot.master().poll(seconds_now());
  EXPECT_LE(robot.master().heartbeats_sent(), sent + 1);
}

TEST(CanopenMaster, HeartbeatKeepsItsPeriodAndRestartsAfterAStall) {
  auto bus = can::open_transport(unique_bus("inproc"));
  canopen::Master m(*bus, {});
  std::vector<double> sent_at;
  for (int k = 0; k < 100; ++k) {  // 200 ms of 2 ms cycles on a made-up clock
    const auto before = m.heartbeats_sent();
    m.poll(10.0 + k * 0.002);
    if (m.heartbeats_sent() != before) sent_at.push_back(10.0 + k * 0.002);
  }
  ASSERT_EQ(sent_at.size(), 4u);
  for (std::size_t i = 1; i < sent_at.size(); ++i)
    EXPECT_NEAR(sent_at[i] - sent_at[i - 1], 0.050, 1e-9);
  // A stall of 1 s: one heartbeat at once on the first cycle after it, then 50 ms again.
  const auto before = m.heartbeats_sent();
  m.poll(11.2);
  EXPECT_EQ(m.heartbeats_sent(), before + 1);
  m.poll(11.202);
  m.poll(11.249);
  EXPECT_EQ(m.heartbeats_sent(), before + 1);
  m.poll(11.250);
  EXPECT_EQ(m.heartbeats_sent(), before + 2);
}

// The loop stalls (kill -STOP) for 300 ms: every node protects itself and says so; a master
// that boots afterwards (a restarted daemon) finds it in the nodes before resetting them.
TEST(CanopenMaster, AStalledMasterIsLostByEveryNodeAndARestartFindsItInTheirErrors) {
  const std::string uri = unique_bus("inproc");
  Robot robot(uri);
  robot.boot();
  robot.run(100, [](int i, int k) { return i == 0 ? k * 40 : 0; });  // drive 1 at 20 mm/s
  ASSERT_TRUE(robot.all_enabled());
  std::this_thread::sleep_for(300ms);  // nothing from the master: no heartbeat, no SYNC
  robot.run(50);
  for (const std::uint8_t node : {1, 2, 3, 10}) {
    const MasterEvent* e = nullptr;
    for (const auto& ev : robot.events)
      if (ev.kind == EventKind::emcy && ev.node == node && ev.emcy.error_code == 0x8130) e = &ev;
    ASSERT_NE(e, nullptr) << "EMCY 0x8130 from node " << int(node);
    EXPECT_EQ(e->emcy.error_register, 0x11);
    EXPECT_EQ(robot.master().nmt_state(robot.master().slot_of(node)),
              canopen::NmtState::pre_operational);
  }
  robot.sim().inspect([](const sim::SimDevice& d) {
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(d.drive_state(i), PowerState::switch_on_disabled) << i;
    EXPECT_FALSE(d.buckle_powered());
  });
  // A new master on the same bus (the daemon restarted): its boot reads what the nodes kept.
  auto bus = can::open_transport(uri);
  std::this_thread::sleep_for(300ms);  // the first master has fallen silent again
  canopen::Master restarted(*bus, {});
  restarted.boot();
  int found = 0;
  MasterEvent e;
  while (restarted.pop_event(e)) {
    if (e.kind != EventKind::logged_error) continue;
    ++found;
    EXPECT_EQ(e.emcy.error_code, 0x8130) << int(e.node);
    EXPECT_EQ(e.emcy.error_register & 0x10, 0x10) << int(e.node);
  }
  EXPECT_EQ(found, 4);
}

TEST(CanopenBusLoad, RefusesAConfigurationOverEightyPercent) {
  auto bus = can::open_transport(unique_bus("inproc"));
  canopen::MasterConfig fast;
  fast.cycle_hz = 1000.0;
  EXPECT_THROW(canopen::Master(*bus, fast), can::BusLoadError);
  canopen::MasterConfig normal;
  EXPECT_NO_THROW(canopen::Master(*bus, normal));
}

// ---- every injectable fault reaches the master ------------------------------------------

class FaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    robot_ = std::make_unique<Robot>(unique_bus("inproc"));
    robot_->boot();
    robot_->run(50);
    ASSERT_TRUE(robot_->all_enabled());
  }
  // Injects `fault` now (device time) and runs `cycles` cycles.
  double inject_now(const char* text, int cycles = 250) {
    double device_now = 0.0;
    robot_->sim().inspect([&](const sim::SimDevice& d) { device_now = d.time_s(); });
    sim::FaultSpec f = sim::parse_fault(text);
    f.at_s = device_now;
    robot_->sim().inject(f);
    const double t = seconds_now();
    robot_->run(cycles);
    return t;
  }
  std::unique_ptr<Robot> robot_;
};

TEST_F(FaultTest, DriveFaultArrivesAsEmcyAndFaultState) {
  inject_now("drive-fault:2@0", 50);
  const MasterEvent* e = robot_->find(EventKind::emcy, 2);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->emcy.error_code, 0x2310);
  EXPECT_EQ(e->emcy.error_register, 0x03);
  EXPECT_EQ(e->emcy.manufacturer[0], 2);
  // The loop's helper resets the fault (the hazard is a one-off), so the drive comes back.
  EXPECT_TRUE(robot_->all_enabled());
}

TEST_F(FaultTest, HeartbeatLossIsDetectedWithinTheConsumerTime) {
  const double t = inject_now("heartbeat-loss:3@0", 250);
  const MasterEvent* e = robot_->find(EventKind::heartbeat_lost, 3);
  ASSERT_NE(e, nullptr);
  EXPECT_LE(e->t_s - t, 0.3 + 0.1 + 0.02);  // 3 × 100 ms after the last heartbeat at most
  EXPECT_EQ(robot_->find(EventKind::heartbeat_lost, 1), nullptr);
}

TEST_F(FaultTest, NodeRebootArrivesAsBootUp) {
  inject_now("node-reboot:1@0", 50);
  ASSERT_NE(robot_->find(EventKind::boot_up, 1), nullptr);
  // Pre-operational after the reboot: it sends no PDOs until configured again.
  const auto count = robot_->master().drive(0).tpdo1_count;
  robot_->run(20);
  EXPECT_EQ(robot_->master().drive(0).tpdo1_count, count);
}

TEST_F(FaultTest, BusOffAndRestartArriveAsBusStates) {
  inject_now("bus-off@0", 200);
  const MasterEvent* off = robot_->find(EventKind::bus_state);
  ASSERT_NE(off, nullptr);
  EXPECT_EQ(off->bus, can::BusState::bus_off);
  bool restarted = false;
  for (const auto& e : robot_->events)
    restarted = restarted || (e.kind == EventKind::bus_state && e.bus == can::BusState::restarted);
  EXPECT_TRUE(restarted);
}

TEST_F(FaultTest, FrameDropStopsThatDrivesPdos) {
  robot_->run(1);
  const auto before = robot_->master().drive(1).tpdo1_count;
  const auto other = robot_->master().drive(0).tpdo1_count;
  inject_now("frame-drop:2@0", 30);  // 60 ms of a 100 ms drop
  EXPECT_LE(robot_->master().drive(1).tpdo1_count - before, 2u);
  EXPECT_GE(robot_->master().drive(0).tpdo1_count - other, 25u);
}

TEST_F(FaultTest, FrameDelayMakesPdosLate) {
  // Count cycles in which the drive's TPDO did not arrive before the next cycle began.
  double device_now = 0.0;
  robot_->sim().inspect([&](const sim::SimDevice& d) { device_now = d.time_s(); });
  robot_->sim().inject({sim::FaultKind::frame_delay, 3, device_now});
  int late = 0;
  auto previous = robot_->master().drive(2).tpdo1_count;
  for (int k = 0; k < 25; ++k) {
    robot_->run(1);
    const auto now = robot_->master().drive(2).tpdo1_count;
    if (now == previous) ++late;
    previous = now;
  }
  EXPECT_GE(late, 1);
  EXPECT_EQ(robot_->master().drive(2).tpdo1_count > 0, true);
}

TEST_F(FaultTest, LoadCellFaultsShowInTheForces) {
  const int before = robot_->master().drive(0).force_decinewton;
  double device_now = 0.0;
  robot_->sim().inspect([&](const sim::SimDevice& d) { device_now = d.time_s(); });
  robot_->sim().inject({sim::FaultKind::load_spike, 1, device_now});
  int peak = 0;
  for (int k = 0; k < 20; ++k) {
    robot_->run(1);
    peak = std::max(peak, robot_->master().drive(0).force_decinewton - before);
  }
  EXPECT_GT(peak, 3000);  // +400 N
  robot_->sim().inject({sim::FaultKind::load_noise, 2, device_now});
  double sum = 0, sum_sq = 0;
  for (int k = 0; k < 200; ++k) {
    robot_->run(1);
    const double f = robot_->master().drive(1).force_decinewton / 10.0;
    sum += f;
    sum_sq += f * f;
  }
  const double sd = std::sqrt(sum_sq / 200 - (sum / 200) * (sum / 200));
  EXPECT_GT(sd, 25.0);
  robot_->sim().inject({sim::FaultKind::load_stuck, 3, device_now});
  robot_->run(5);
  const int stuck = robot_->master().drive(2).force_decinewton;
  robot_->run(100, [](int i, int k) { return i == 2 ? k * 20 : 0; });  // move leg 3
  EXPECT_EQ(robot_->master().drive(2).force_decinewton, stuck);
}

TEST_F(FaultTest, EncoderJumpShowsInThePosition) {
  const auto before = robot_->master().drive(1).position_um;
  inject_now("encoder-jump:2@0", 10);
  // +5 mm, less what the drive's own loop pulls back in the cycle before the master's
  // target follows the jumped reading.
  EXPECT_NEAR(robot_->master().drive(1).position_um - before, 5000, 300);
}

TEST_F(FaultTest, SpasmRampsTheForces) {
  const auto force = [this] {
    double m = 0;
    for (int i = 0; i < 3; ++i)
      m = std::max(m, std::abs(robot_->master().drive(i).force_decinewton / 10.0));
    return m;
  };
  const double before = force();
  inject_now("spasm@0", 500);
  EXPECT_GT(force(), before + 150.0);
}

TEST_F(FaultTest, StopButtonAndStrapOpenArriveFromTheIoNode) {
  inject_now("stop-button@0", 20);
  EXPECT_TRUE(robot_->master().io().stop_pressed);
  EXPECT_TRUE(robot_->master().io().strap_closed);
  inject_now("strap-open@0", 20);
  EXPECT_FALSE(robot_->master().io().strap_closed);
}

}  // namespace
}  // namespace ankle

#include "support/alloc_counter.hpp"
#include "support/process.hpp"

namespace ankle {
namespace {

TEST(AnkleSimProcess, JoinsAUdpBusAsTheWholeDevice) {
  const std::string uri = unique_bus("udp", 1000);
  test::ChildProcess sim(ANKLE_SIM_BIN, {"--bus", uri, "--inject", "stop-button@1.0"});
  std::this_thread::sleep_for(200ms);  // let it bind its slot and send its boot-ups
  auto bus = can::open_transport(uri);
  canopen::Master master(*bus, {});
  master.boot();  // resets every node: the boot-ups it waits for come from the other process
  std::array<std::uint16_t, 3> cw{};
  bool enabled = false, stop_seen = false;
  auto next = Clock::now();
  for (int k = 0; k < 750 && !(enabled && stop_seen); ++k) {
    master.poll(seconds_now());
    enabled = true;
    for (int i = 0; i < 3; ++i) {
      const auto s = canopen::decode_statusword(master.drive(i).statusword);
      enabled = enabled && s == PowerState::operation_enabled;
      cw[static_cast<std::size_t>(i)] =
          canopen::controlword_towards_enabled(s, cw[static_cast<std::size_t>(i)]);
      master.set_drive_command(i, cw[static_cast<std::size_t>(i)], master.drive(i).position_um);
    }
    stop_seen = stop_seen || master.io().stop_pressed;
    master.send_cycle();
    next += 2ms;
    std::this_thread::sleep_until(next);
  }
  EXPECT_TRUE(enabled);
  EXPECT_TRUE(stop_seen);  // the fault given on its command line
  EXPECT_EQ(sim.terminate(), 0);
}

TEST(Cia402Drive, QuickStopBringsTheDriveToRestAndDisablesIt) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  robot.run(50);
  ASSERT_TRUE(robot.all_enabled());
  // Moving at 20 mm/s, then quick stop on every drive.
  robot.run(100, [](int i, int k) { return i == 0 ? k * 40 : 0; });
  canopen::Master& m = robot.master();
  auto next = Clock::now();
  bool saw_quick_stop = false;
  for (int k = 0; k < 200; ++k) {
    m.poll(seconds_now());
    for (int i = 0; i < 3; ++i)
      m.set_drive_command(i, canopen::controlword::kQuickStop, m.drive(i).position_um);
    saw_quick_stop = saw_quick_stop || canopen::decode_statusword(m.drive(0).statusword) ==
                                           PowerState::quick_stop_active;
    m.send_cycle();
    next += 2ms;
    std::this_thread::sleep_until(next);
  }
  EXPECT_TRUE(saw_quick_stop);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(canopen::decode_statusword(m.drive(i).statusword), PowerState::switch_on_disabled)
        << i;
    EXPECT_EQ(m.drive(i).velocity_um_s, 0) << i;
  }
}

TEST(Cia401Io, TheMasterPowersAndReleasesTheBuckle) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  robot.master().set_buckle_powered(true);
  robot.run(10);
  robot.sim().inspect([](const sim::SimDevice& d) { EXPECT_TRUE(d.buckle_powered()); });
  robot.master().set_buckle_powered(false);
  robot.run(3);
  robot.sim().inspect([](const sim::SimDevice& d) { EXPECT_FALSE(d.buckle_powered()); });
}

TEST(CanopenMaster, CyclicPathDoesNotAllocate) {
  Robot robot(unique_bus("inproc"));
  robot.boot();
  robot.run(50);
  ASSERT_TRUE(robot.all_enabled());
  canopen::Master& m = robot.master();
  MasterEvent e;
  const test::AllocationScope scope;
  for (int k = 0; k < 200; ++k) {
    m.poll(seconds_now());
    while (m.pop_event(e)) {
    }
    for (int i = 0; i < 3; ++i)
      m.set_drive_command(i, canopen::controlword::kEnableOperation, m.drive(i).position_um);
    m.send_cycle();
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(scope.allocations(), 0u);  // this thread's allocations: the simulator runs in its own
  EXPECT_GT(m.drive(0).tpdo1_count, 100u);
}

}  // namespace
}  // namespace ankle

namespace ankle {
namespace {

// Boots in real time, then runs 4 s of simulated time synchronously: the same every time.
std::vector<std::int32_t> fast_run(std::uint64_t seed) {
  const std::string uri = unique_bus("inproc");
  sim::SimConfig config;
  config.seed = seed;
  auto runner = std::make_unique<sim::SimRunner>(std::make_unique<sim::SimDevice>(config),
                                                 can::open_transport(uri));
  auto bus = can::open_transport(uri);
  canopen::Master master(*bus, {});
  master.boot();
  auto [device, device_bus] = runner->release();
  sim::SimStepper stepper(std::move(device), std::move(device_bus));
  double t = stepper.device().time_s();
  stepper.device().inject({sim::FaultKind::load_noise, 1, t + 1.0});
  master.restart_heartbeat_watch(t);
  std::array<std::uint16_t, 3> cw{};
  std::vector<std::int32_t> trace;
  for (int k = 0; k < 2000; ++k) {
    t += 0.002;
    master.poll(t);
    for (int i = 0; i < 3; ++i) {
      const auto s = canopen::decode_statusword(master.drive(i).statusword);
      cw[static_cast<std::size_t>(i)] =
          canopen::controlword_towards_enabled(s, cw[static_cast<std::size_t>(i)]);
      const std::int32_t target = s == PowerState::operation_enabled
                                      ? static_cast<std::int32_t>(5000 * std::sin(k * 0.004))
                                      : master.drive(i).position_um;
      master.set_drive_command(i, cw[static_cast<std::size_t>(i)], target);
    }
    master.send_cycle();
    stepper.step(t);
    trace.push_back(master.drive(0).position_um);
    trace.push_back(master.drive(0).force_decinewton);
  }
  MasterEvent e;
  while (master.pop_event(e))
    EXPECT_NE(e.kind, EventKind::heartbeat_lost);
  return trace;
}

TEST(SimStepper, SimulatedTimeRunsAreRepeatableAndFasterThanRealTime) {
  const auto t0 = Clock::now();
  const auto a = fast_run(11);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto b = fast_run(11);
  const auto c = fast_run(12);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);       // the seed changes the load-cell noise
  EXPECT_LT(wall, 4.0);  // 4 s of device time, boot included, in less wall time
  EXPECT_GT(*std::max_element(a.begin(), a.end()), 4000);  // it moved (positions in µm)
}

}  // namespace
}  // namespace ankle
