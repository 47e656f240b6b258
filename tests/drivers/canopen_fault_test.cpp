// Every injectable fault of the simulated device reaching the master (EMCY, states, PDOs,
// forces, I/O), the ankle-sim process on a UDP bus, CiA 402 quick stop and CiA 401 buckle, the
// allocation-free cyclic path, and repeatable simulated-time runs.
#include <vector>

#include "canopen_robot.hpp"

namespace ankle {
namespace {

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
  // The drop lasts 100 ms of the simulator's (real) time. Judged by the time of each cycle, not
  // by a count of cycles, which a loaded machine stretches: from 10 ms after the injection (a
  // TPDO already on its way may still arrive) to 90 ms, drive 2 sends nothing, drive 1 goes on.
  const double t0 = inject_now("frame-drop:2@0", 0);
  struct Sample {
    double t_s;
    std::uint64_t dropped_drive, other_drive;
  };
  std::vector<Sample> inside;
  while (seconds_now() - t0 < 0.09) {
    robot_->run(1);
    const double t = seconds_now() - t0;
    if (t >= 0.01 && t < 0.09)
      inside.push_back(
          {t, robot_->master().drive(1).tpdo1_count, robot_->master().drive(0).tpdo1_count});
  }
  ASSERT_GE(inside.size(), 5u) << "too few cycles inside the drop to judge it";
  EXPECT_EQ(inside.back().dropped_drive, inside.front().dropped_drive);
  EXPECT_GT(inside.back().other_drive, inside.front().other_drive);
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
  const int before = robot_->master().drive(0).force_units;
  double device_now = 0.0;
  robot_->sim().inspect([&](const sim::SimDevice& d) { device_now = d.time_s(); });
  robot_->sim().inject({sim::FaultKind::load_spike, 1, device_now});
  int peak = 0;
  for (int k = 0; k < 20; ++k) {
    robot_->run(1);
    peak = std::max(peak, robot_->master().drive(0).force_units - before);
  }
  EXPECT_GT(peak, 3000);  // +400 N
  robot_->sim().inject({sim::FaultKind::load_noise, 2, device_now});
  double sum = 0, sum_sq = 0;
  for (int k = 0; k < 200; ++k) {
    robot_->run(1);
    const double f = robot_->master().drive(1).force_units / 10.0;
    sum += f;
    sum_sq += f * f;
  }
  const double sd = std::sqrt(sum_sq / 200 - (sum / 200) * (sum / 200));
  EXPECT_GT(sd, 25.0);
  robot_->sim().inject({sim::FaultKind::load_stuck, 3, device_now});
  robot_->run(5);
  const int stuck = robot_->master().drive(2).force_units;
  robot_->run(100, [](int i, int k) { return i == 2 ? k * 20 : 0; });  // move leg 3
  EXPECT_EQ(robot_->master().drive(2).force_units, stuck);
}

TEST_F(FaultTest, EncoderJumpShowsInThePosition) {
  const auto before = robot_->master().drive(1).position_increments;
  inject_now("encoder-jump:2@0", 10);
  // +5 mm, less what the drive's own loop pulls back in the cycle before the master's
  // target follows the jumped reading.
  EXPECT_NEAR(robot_->master().drive(1).position_increments - before, 5000, 300);
}

TEST_F(FaultTest, SpasmRampsTheForces) {
  const auto force = [this] {
    double m = 0;
    for (int i = 0; i < 3; ++i)
      m = std::max(m, std::abs(robot_->master().drive(i).force_units / 10.0));
    return m;
  };
  const double before = force();
  inject_now("spasm@0", 0);
  // 60 N·m/s for 1 s of the device's own time, however long a loaded host (ASan, CI's other
  // tests) takes to give the simulator's thread that second: 500 cycles of the master's were
  // 0.2 s of it once.
  const auto device_time = [this] {
    double t = 0.0;
    robot_->sim().inspect([&](const sim::SimDevice& d) { t = d.time_s(); });
    return t;
  };
  const double from = device_time();
  for (int k = 0; k < 100 && device_time() - from < 1.0; ++k)
    robot_->run(50);
  robot_->run(5);  // the forces of that second on the bus
  ASSERT_GE(device_time() - from, 1.0);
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
#include "support/master_config.hpp"
#include "support/process.hpp"

namespace ankle {
namespace {

TEST(AnkleSimProcess, JoinsAUdpBusAsTheWholeDevice) {
  const std::string uri = unique_bus("udp", 1000);
  test::ChildProcess sim(ANKLE_SIM_BIN, {"--bus", uri, "--inject", "stop-button@1.0"});
  std::this_thread::sleep_for(200ms);  // let it bind its slot and send its boot-ups
  auto bus = can::open_transport(uri);
  canopen::Master master(*bus, test::master_config());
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
      master.set_drive_command(i, cw[static_cast<std::size_t>(i)],
                               master.drive(i).position_increments);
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
      m.set_drive_command(i, canopen::controlword::kQuickStop, m.drive(i).position_increments);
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
    EXPECT_EQ(m.drive(i).velocity_increments_s, 0) << i;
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
      m.set_drive_command(i, canopen::controlword::kEnableOperation,
                          m.drive(i).position_increments);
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
  canopen::Master master(*bus, test::master_config());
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
                                      : master.drive(i).position_increments;
      master.set_drive_command(i, cw[static_cast<std::size_t>(i)], target);
    }
    master.send_cycle();
    stepper.step(t);
    trace.push_back(master.drive(0).position_increments);
    trace.push_back(master.drive(0).force_units);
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
