// The supervisor's rows for active programs (docs/safety.md, "Active programs"), on the
// supervisor alone: the passive reactions a patient's effort triggers by design are off, and
// each active bound stops within its stated latency, with the action of its row.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "ankle/core/units.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::safety {
namespace {

constexpr double kCycle = 0.002;
constexpr double kDeg = core::kPi / 180.0;

class ActiveSupervision : public ::testing::Test {
 protected:
  void SetUp() override { fresh(); }
  /// A supervisor past its start-up latch, with no events.
  void fresh() {
    sup_ = Supervisor(SafetyLimits{}, kCycle);
    ASSERT_EQ(sup_.reset(calm()), ResetResult::ok);
    SafetyEvent e;
    while (sup_.pop_event(e)) {
    }
  }
  Measurements calm() const {
    Measurements m;
    m.t_s = t_;
    m.force_n = {80, -60, 20};
    m.in_motion = true;
    m.active = true;
    m.active_bounds.axis = 0;
    m.active_bounds.speed_rad_s = 10 * kDeg;
    m.active_bounds.torque_nm = 40.0;
    m.active_bounds.positive_rad = 10 * kDeg;
    m.active_bounds.negative_rad = 10 * kDeg;
    m.active_bounds.spasm_rate_nm_s = 100.0;
    // Legs 0.1 m/rad: a unit torque needs 10 N a leg, so 300 N hold 30 N·m.
    m.jacobian = 0.1 * core::Mat3::Identity();
    return m;
  }
  Verdict run(Measurements m) {
    t_ += kCycle;
    m.t_s = t_;
    return sup_.check(m);
  }
  bool raised(Hazard h) {
    SafetyEvent e;
    bool found = false;
    while (sup_.pop_event(e))
      found = found || e.kind == h;
    return found;
  }
  Supervisor sup_{SafetyLimits{}, kCycle};
  double t_ = 0.0;
};

TEST_F(ActiveSupervision, APatientPushingAgainstTheMotionIsNoLoadReversal) {
  Measurements m = calm();
  m.commanded_leg_velocity_m_s = {0.01, 0, 0};
  m.force_n = {250, -60, 20};  // past the 200 N reversal against the motion
  m.active = false;
  EXPECT_EQ(run(m).action, Action::reverse_to_neutral) << "a passive session reverses";
  fresh();
  m.active = true;
  for (int k = 0; k < 10; ++k)
    EXPECT_EQ(run(m).action, Action::none);
  EXPECT_FALSE(raised(Hazard::load_reversal));
}

TEST_F(ActiveSupervision, AFastChangeOfForceIsLeftToTheSpasmCheck) {
  Measurements m = calm();
  run(m);
  m.force_n[0] += 10.0;  // 5000 N/s: past the passive 3000 N/s force-rate limit
  EXPECT_EQ(run(m).action, Action::none);
  EXPECT_FALSE(raised(Hazard::force_fluctuation));
}

TEST_F(ActiveSupervision, TorquePastThePatientsBoundStopsInTheCycle) {
  Measurements m = calm();
  // Up to 29.9 N·m at 50 N·m/s (no spasm): within 40 N·m and the device's 30 N·m.
  for (double tau = 0.0; tau < 29.9; tau += 50.0 * kCycle) {
    m.torque_nm = {tau, 0, 0};
    ASSERT_EQ(run(m).action, Action::none) << tau;
  }
  m.torque_nm = {30.05, 0, 0};  // the device's limit at this pose comes before the patient's
  const Verdict v = run(m);
  EXPECT_EQ(v.action, Action::quick_stop_release_buckle);
  SafetyEvent e;
  ASSERT_TRUE(sup_.pop_event(e));
  EXPECT_EQ(e.kind, Hazard::torque_over_limit);
  EXPECT_NEAR(e.limit, 30.0, 1e-9);
  EXPECT_EQ(e.quantity, Quantity::torque_nm);
}

TEST_F(ActiveSupervision, DeviceTorqueLimitIsTheLegsForceLimitThroughTheJacobian) {
  core::Mat3 j;
  j << 0.1, 0.02, 0.0, -0.05, 0.08, 0.01, 0.03, -0.02, 0.12;
  for (int axis = 0; axis < 3; ++axis) {
    const double limit = device_torque_limit_nm(j, axis, 300.0);
    core::Vec3 tau = core::Vec3::Zero();
    tau[axis] = limit;
    const core::Vec3 f = j.transpose().inverse() * tau;
    EXPECT_NEAR(f.cwiseAbs().maxCoeff(), 300.0, 1e-9) << "a leg at its limit, axis " << axis;
  }
}

TEST_F(ActiveSupervision, SpeedBeyondTheModesLimitStops) {
  Measurements m = calm();
  m.measured_rate_rad_s = {14.9 * kDeg, 0, 0};  // 1.5 × 10 °/s
  EXPECT_EQ(run(m).action, Action::none);
  m.measured_rate_rad_s = {15.1 * kDeg, 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(raised(Hazard::speed_exceeded));
}

// docs/safety.md's admittance row "the foot accelerates too fast": the commanded acceleration is
// bounded in active programs as in passive ones, whatever the mode's own (45 °/s²) allows.
TEST_F(ActiveSupervision, ACommandedAccelerationBeyondTheDevicesStopsInTheCycle) {
  Measurements m = calm();
  m.commanded_rate_rad_s = {5 * kDeg, 0, 0};
  m.commanded_accel_rad_s2 = {59.5 * kDeg, 0, 0};
  EXPECT_EQ(run(m).action, Action::none);
  m.commanded_accel_rad_s2 = {0, 0, -60.5 * kDeg};  // about another axis than the program's
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(raised(Hazard::acceleration_exceeded));
  for (int axis = 0; axis < 3; ++axis) {  // a NaN on any axis fails closed
    ASSERT_EQ(sup_.reset(calm()), ResetResult::ok);
    m.commanded_accel_rad_s2 = core::Vec3::Zero();
    m.commanded_accel_rad_s2[axis] = std::nan("");
    EXPECT_EQ(run(m).action, Action::quick_stop) << "NaN about axis " << axis;
  }
}

TEST_F(ActiveSupervision, TheVirtualWallsStopInTheCycle) {
  Measurements m = calm();
  m.measured_pose = {11.9 * kDeg, 0, 0};  // the 10° range + the 2° margin
  EXPECT_EQ(run(m).action, Action::none);
  m.measured_pose = {12.1 * kDeg, 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(raised(Hazard::virtual_wall));
  ASSERT_EQ(sup_.reset(calm()), ResetResult::ok);
  m.measured_pose = {-12.1 * kDeg, 0, 0};
  EXPECT_EQ(run(m).action, Action::quick_stop);
  ASSERT_EQ(sup_.reset(calm()), ResetResult::ok);
  m.measured_pose = {std::nan(""), 0, 0};  // an angle that is no number fails closed
  EXPECT_EQ(run(m).action, Action::quick_stop);
  EXPECT_TRUE(raised(Hazard::virtual_wall));
}

// Eigen's maxCoeff keeps a NaN only in the first coefficient: the speed bound read a NaN rate
// about the second or third axis as a small one. Every axis now fails closed, measured or
// commanded.
TEST_F(ActiveSupervision, ARateThatIsNoNumberOnAnyAxisStops) {
  for (const bool commanded : {false, true}) {
    for (int axis = 0; axis < 3; ++axis) {
      fresh();
      Measurements m = calm();
      (commanded ? m.commanded_rate_rad_s : m.measured_rate_rad_s)[axis] = std::nan("");
      EXPECT_EQ(run(m).action, Action::quick_stop)
          << (commanded ? "commanded" : "measured") << " rate, axis " << axis;
      EXPECT_TRUE(raised(Hazard::speed_exceeded));
    }
  }
}

TEST_F(ActiveSupervision, ARunawayStopsWithinItsStatedCyclesAndTheCommandedAccelerationDoesNot) {
  Measurements m = calm();
  // Commanded and measured alike at 40 °/s²: the program's own motion, −4 to +4 °/s.
  m.commanded_accel_rad_s2 = {40 * kDeg, 0, 0};
  for (int k = 0; k < 100; ++k) {
    m.measured_rate_rad_s[0] = -4 * kDeg + 40 * kDeg * k * kCycle;
    ASSERT_EQ(run(m).action, Action::none) << k;
  }
  fresh();
  // Now the foot accelerates at 600 °/s² while nothing is commanded.
  m = calm();
  run(m);
  int cycles = 0;
  for (; cycles < 50; ++cycles) {
    m.measured_rate_rad_s[0] += 600 * kDeg * kCycle;
    if (run(m).action == Action::quick_stop) break;
  }
  EXPECT_GE(cycles + 1, kRunawayCycles);
  // The stated latency: the filter's rise to the threshold (1 to 2 cycles at 600 °/s²) and
  // kRunawayCycles confirmations.
  EXPECT_LE(cycles + 1, kRunawayCycles + 2);
  EXPECT_TRUE(raised(Hazard::runaway));
}

TEST_F(ActiveSupervision, AClocksOrdinaryJitterIsNoRunaway) {
  // An admittance's strokes, at 45 °/s² to 25 °/s and straight back to rest (a pause's ramp
  // mid-stroke), and a foot that follows them as the servo model expects. The loop's clock
  // stamps half the cycles a fraction of a microsecond over the period, as a real clock does.
  // Each of those was modelled as a whole period in which the drives held their target: the
  // model fell behind the foot by half its speed and stopped a correct stroke as a runaway
  // (api.active_adversarial's paused isotonic stroke, CI of stop 34).
  std::mt19937 random(27);
  std::uniform_real_distribution<double> jitter_s(-3e-7, 3e-7);
  Measurements m = calm();
  m.active_bounds.speed_rad_s = 25 * kDeg;
  const double wn = 2.0 * core::kPi * kRunawayServoHz;
  double rate = 0.0, accel = 0.0, commanded = 0.0, direction = 1.0;
  for (int k = 0; k < 5000; ++k) {
    const double previous = commanded;
    commanded = std::clamp(commanded + direction * 45 * kDeg * kCycle, -25 * kDeg, 25 * kDeg);
    if (std::abs(commanded) >= 25 * kDeg) direction = -direction;
    m.commanded_accel_rad_s2 = {(commanded - previous) / kCycle, 0, 0};
    m.commanded_rate_rad_s = {commanded, 0, 0};
    for (int i = 0; i < 20; ++i) {  // the foot: the servo's response, finer than the model's
      accel += kCycle / 20 * (wn * wn * (commanded - rate) - 2 * kRunawayServoDamping * wn * accel);
      rate += kCycle / 20 * accel;
    }
    m.measured_rate_rad_s[0] = rate;
    t_ += jitter_s(random);
    ASSERT_EQ(run(m).action, Action::none) << "cycle " << k;
  }
  EXPECT_FALSE(raised(Hazard::runaway));
}

TEST_F(ActiveSupervision, ARunawayAboutAnotherAxisThanTheProgramsStopsToo) {
  // The program moves axis 0; the foot accelerates about axis 1 (one leg's drive runs away).
  Measurements m = calm();
  run(m);
  int cycles = 0;
  for (; cycles < 50; ++cycles) {
    m.measured_rate_rad_s[1] += 600 * kDeg * kCycle;
    if (run(m).action == Action::quick_stop) break;
  }
  EXPECT_LE(cycles + 1, kRunawayCycles + 2);
  EXPECT_TRUE(raised(Hazard::runaway));
}

TEST_F(ActiveSupervision, ASpasmStopsWhenTheTorqueRisesTooFast) {
  Measurements m = calm();
  // 80 N·m/s: a voluntary push within the patient's 100 N·m/s.
  for (int k = 0; k < 200; ++k) {
    m.torque_nm[0] = 80.0 * k * kCycle;
    if (m.torque_nm[0] > 25.0) break;
    ASSERT_EQ(run(m).action, Action::none) << k;
  }
  fresh();
  m = calm();
  run(m);
  int cycles = 0;
  for (; cycles < 100; ++cycles) {
    m.torque_nm[0] = 200.0 * (cycles + 1) * kCycle;  // twice the setting
    if (run(m).action == Action::quick_stop_release_buckle) break;
  }
  // The 20 Hz filter reaches half its step after 5.5 ms: within 5 cycles.
  EXPECT_LE(cycles + 1, 5);
  EXPECT_TRUE(raised(Hazard::spasm));
}

TEST_F(ActiveSupervision, AStallOfTheLoopIsNoSpasmAndASpasmAfterItStillIs) {
  // A push at 80 N·m/s, within the patient's 100. The loop stalls 80 ms: the late cycle reads
  // the torque sampled before the stall, the next one 6.4 N·m more, built up over the 80 ms (on
  // the loop's 2 ms it was a 640 N·m/s spasm, and the strap was released: api.active_pushing's
  // daemon stopped mid-stroke). A real spasm right after the stall still stops within 5 cycles.
  Measurements m = calm();
  const auto cycle = [&](double dt_s) {
    m.torque_nm[0] = 80.0 * t_;  // sampled at the last cycle's SYNC
    t_ += dt_s - kCycle;         // run() adds the period
    return run(m).action;
  };
  for (int k = 0; k < 50; ++k)
    ASSERT_EQ(cycle(kCycle), Action::none) << k;
  ASSERT_EQ(cycle(0.080), Action::none);
  for (int k = 0; k < 20; ++k)
    ASSERT_EQ(cycle(kCycle), Action::none) << k;
  EXPECT_FALSE(raised(Hazard::spasm));
  int cycles = 0;
  for (; cycles < 100; ++cycles) {
    m.torque_nm[0] += 200.0 * kCycle;  // twice the setting
    if (run(m).action == Action::quick_stop_release_buckle) break;
  }
  EXPECT_LE(cycles + 1, 5);
  EXPECT_TRUE(raised(Hazard::spasm));
}

}  // namespace
}  // namespace ankle::safety
