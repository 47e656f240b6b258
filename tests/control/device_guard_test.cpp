// The reaction time on the bus (docs/safety.md): for each fault that a frame reveals, the CAN trace
// shows the quick-stop controlwords (and the buckle-release frame where the hazard calls for it)
// within one control cycle of that frame. Runs on simulated time, so it is exact.
#include "ankle/control/device_guard.hpp"

#include <linux/can/error.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>

#include "ankle/can/candump.hpp"
#include "ankle/canopen/cia402.hpp"
#include "support/sim_rig.hpp"

namespace ankle::control {
namespace {

constexpr double kCycle = 0.002;

struct Case {
  const char* fault;
  std::function<bool(const can::Frame&)> reveals;
  bool releases_buckle;
};

// ctest lists the case by its fault, not by its bytes.
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.fault;
}

class Reaction : public ::testing::TestWithParam<Case> {};

TEST_P(Reaction, QuickStopAndReleaseFollowTheRevealingFrameWithinOneCycle) {
  static int run = 0;
  // ctest runs each case in its own process, in parallel: the pid keeps the traces apart.
  const std::string trace_path = testing::TempDir() + "/guard_" + std::to_string(::getpid()) + "_" +
                                 std::to_string(run++) + ".log";
  test::SimRig rig(trace_path);
  canopen::Master& master = rig.master();
  const core::Kinematics kinematics(core::Geometry::paper_default());
  safety::Supervisor supervisor(safety::SafetyLimits{}, kCycle);
  DeviceGuard guard(kinematics, supervisor);
  std::array<std::uint16_t, 3> cw{};
  auto cycle = [&] {
    const double t = rig.advance(kCycle);
    master.poll(t);
    for (int i = 0; i < 3; ++i) {
      const auto s = canopen::decode_statusword(master.drive(i).statusword);
      cw[static_cast<std::size_t>(i)] =
          canopen::controlword_towards_enabled(s, cw[static_cast<std::size_t>(i)]);
      master.set_drive_command(i, cw[static_cast<std::size_t>(i)],
                               master.drive(i).position_increments);
    }
    Commanded c;
    for (int i = 0; i < 3; ++i)
      c.displacement_m[i] = master.drive(i).position_increments * 1e-6;
    const safety::Verdict v = guard.step(master, t, c, false, 0.0);
    master.send_cycle();
    rig.step_device();
    return v;
  };
  // Start-up: latched until reset (drives held in quick stop), then enabled.
  for (int k = 0; k < 20; ++k)
    EXPECT_TRUE(cycle().latched);
  ASSERT_EQ(supervisor.reset(guard.measurements()), safety::ResetResult::ok);
  for (int k = 0; k < 100; ++k)
    ASSERT_EQ(cycle().action, safety::Action::none) << k;
  for (int i = 0; i < 3; ++i)
    ASSERT_EQ(canopen::decode_statusword(master.drive(i).statusword),
              canopen::PowerState::operation_enabled);

  {
    // Start-up: only the restart latch; the strap is unknown (not open) until the I/O node
    // first reports it (the UI once showed a false "strap open" alarm at every start).
    safety::SafetyEvent early;
    while (supervisor.pop_event(early))
      EXPECT_EQ(early.kind, safety::Hazard::restart) << safety::to_string(early.kind);
  }
  sim::FaultSpec f = sim::parse_fault(GetParam().fault);
  f.at_s = rig.device().time_s();
  const double injected = rig.now_s();
  rig.device().inject(f);
  bool stopped = false;
  for (int k = 0; k < 100 && !stopped; ++k)
    stopped = cycle().latched;
  for (int k = 0; k < 5; ++k)
    cycle();
  ASSERT_TRUE(stopped) << GetParam().fault;
  rig.flush_trace();

  std::optional<double> revealed, quick_stop, released;
  std::optional<bool> buckle_before;  // the last buckle frame before the fault
  for (const auto& r : can::read_candump_file(trace_path)) {
    if (r.timestamp_s < injected) {
      if (r.frame.id == 0x20A && r.frame.dlc == 1) buckle_before = (r.frame.data[0] & 1) != 0;
      continue;
    }
    const can::Frame& fr = r.frame;
    if (!revealed && GetParam().reveals(fr)) revealed = r.timestamp_s;
    if (!revealed) continue;
    if (!quick_stop && fr.id >= 0x201 && fr.id <= 0x203 && fr.dlc == 6 && fr.data[0] == 0x02 &&
        fr.data[1] == 0)
      quick_stop = r.timestamp_s;
    if (!released && fr.id == 0x20A && fr.dlc == 1 && (fr.data[0] & 1) == 0) {
      released = r.timestamp_s;
    }
  }
  ASSERT_EQ(buckle_before, std::optional<bool>(true))
      << "the buckle held the strap before the fault";
  ASSERT_TRUE(revealed.has_value()) << "no revealing frame in the trace";
  ASSERT_TRUE(quick_stop.has_value());
  EXPECT_LE(*quick_stop - *revealed, kCycle + 1e-9) << GetParam().fault;
  if (GetParam().releases_buckle) {
    ASSERT_TRUE(released.has_value());
    EXPECT_LE(*released - *revealed, kCycle + 1e-9);
  } else {
    EXPECT_FALSE(released.has_value()) << "strap opened: the buckle stays powered";
  }
  EXPECT_TRUE(supervisor.latched());
  safety::SafetyEvent event;
  while (supervisor.pop_event(event)) {
    // A fault that silences a drive also silences its load cell: force_missing follows with
    // its own action (quick stop); the release is the revealing hazard's.
    if (event.t_s >= injected && event.kind != safety::Hazard::force_missing) {
      SCOPED_TRACE(std::string(safety::to_string(event.kind)));
      EXPECT_EQ(event.action == safety::Action::quick_stop_release_buckle,
                GetParam().releases_buckle)
          << safety::to_string(event.kind) << " value " << event.value << " limit " << event.limit;
    }
  }
  std::remove(trace_path.c_str());
}

// Legs whose lengths no pose fits (here: all three retracted by the same ~45 mm, inside the
// stroke) leave forward kinematics without an answer; the measured pose would stay at the last
// good one and the ROM and speed checks would watch the past. The guard reports it.
TEST(DeviceGuard, AFailedForwardKinematicsStopsTheDrives) {
  test::SimRig rig;
  canopen::Master& master = rig.master();
  const core::Kinematics kinematics(core::Geometry::paper_default());
  safety::SafetyLimits limits;  // as wide as the mechanism: only the pose check is left
  limits.rom = {1.2, 1.2, 1.2, 1.2, 1.2, 1.2};
  limits.force_n = limits.fluctuation_std_n = 1e6;  // the simulated foot resists out there
  limits.force_rate_n_s = 1e9;
  limits.stuck_motion_m = 1.0;  // its force is flat while the legs move (no load)
  // and out there the cell saturates (i16 of 0.1 N) while the drive's effort goes on rising
  limits.stuck_effort_n = 1e6;
  safety::Supervisor supervisor(limits, kCycle);
  DeviceGuard guard(kinematics, supervisor);
  std::array<std::uint16_t, 3> cw{};
  double target_m = 0.0;
  auto cycle = [&] {
    const double t = rig.advance(kCycle);
    master.poll(t);
    Commanded c;
    for (int i = 0; i < 3; ++i) {
      const auto s = static_cast<std::size_t>(i);
      cw[s] = canopen::controlword_towards_enabled(
          canopen::decode_statusword(master.drive(i).statusword), cw[s]);
      master.set_drive_command(i, cw[s], static_cast<std::int32_t>(std::lround(target_m * 1e6)));
      c.displacement_m[i] = master.drive(i).position_increments * 1e-6;
    }
    const safety::Verdict v = guard.step(master, t, c, false, 0.0);
    master.send_cycle();
    rig.step_device();
    return v;
  };
  for (int k = 0; k < 20; ++k)
    (void)cycle();
  ASSERT_EQ(supervisor.reset(guard.measurements()), safety::ResetResult::ok);
  bool stopped = false;
  double stopped_at_m = 0.0;
  for (int k = 0; k < 5000 && !stopped; ++k) {
    target_m = std::max(target_m - 10e-6, -0.060);  // 5 mm/s inwards, all three legs
    const safety::Verdict v = cycle();
    stopped = v.latched;
    stopped_at_m = master.drive(0).position_increments * 1e-6;
  }
  ASSERT_TRUE(stopped) << "the legs reached " << stopped_at_m * 1e3 << " mm unsupervised";
  EXPECT_FALSE(guard.measurements().pose_known);
  EXPECT_LT(stopped_at_m, -0.030);  // far out, but inside the ±100 mm stroke
  safety::SafetyEvent e, pose_event;
  while (supervisor.pop_event(e))
    if (e.kind == safety::Hazard::pose_unknown) pose_event = e;
  EXPECT_EQ(pose_event.kind, safety::Hazard::pose_unknown);
  EXPECT_EQ(pose_event.action, safety::Action::quick_stop);
  for (int k = 0; k < 50; ++k)
    (void)cycle();
  for (int i = 0; i < 3; ++i)  // the guard's quick stop reached the drives
    EXPECT_NE(canopen::decode_statusword(master.drive(i).statusword),
              canopen::PowerState::operation_enabled)
        << i;
}

INSTANTIATE_TEST_SUITE_P(
    Faults, Reaction,
    ::testing::Values(
        Case{"drive-fault:2@0", [](const can::Frame& f) { return f.id == 0x082 && f.dlc == 8; },
             true},
        Case{"node-reboot:3@0",
             [](const can::Frame& f) { return f.id == 0x703 && f.dlc == 1 && f.data[0] == 0; },
             true},
        Case{"bus-off@0", [](const can::Frame& f) { return f.error && (f.id & CAN_ERR_BUSOFF); },
             true},
        Case{"load-spike:1@0",
             [](const can::Frame& f) {
               return f.id == 0x281 &&
                      std::abs(static_cast<std::int16_t>(f.data[0] | f.data[1] << 8)) > 3000;
             },
             true},
        Case{"stop-button@0", [](const can::Frame& f) { return f.id == 0x18A && (f.data[0] & 2); },
             true},
        Case{"strap-open@0", [](const can::Frame& f) { return f.id == 0x18A && !(f.data[0] & 1); },
             false}),
    [](const ::testing::TestParamInfo<Case>& param) {
      std::string name = param.param.fault;
      name = name.substr(0, name.find('@'));
      for (char& ch : name)
        ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return name;
    });

}  // namespace
}  // namespace ankle::control
