// Active programs in core (active_program.hpp, active_motion.hpp): validation in words naming the
// field, an isometric protocol's contractions scored against a known push, isokinetic strokes at
// the set speed with their work, and no allocation per cycle. The device runs come in
// tests/control/active_engine_test.cpp.
#include "ankle/core/active_motion.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ankle/core/limits.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::core {
namespace {

constexpr double kDt = 0.002;
constexpr double kDeg = kPi / 180.0;

std::string refused(const ActiveSpec& s) {
  try {
    ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
    return "accepted";
  } catch (const PlanError& e) {
    return e.field() + ": " + e.what();
  }
}

TEST(ActiveProgram, RefusesSettingsOutOfBoundsNamingTheField) {
  ActiveSpec s;
  EXPECT_EQ(refused(s), "accepted");
  s.isometric.angle_rad = 80 * kDeg;
  EXPECT_NE(refused(s).find("angle_deg"), std::string::npos) << refused(s);
  s = {};
  s.torque_limit_nm = 500;
  EXPECT_NE(refused(s).find("torque_limit_nm"), std::string::npos);
  s = {};
  s.torque.cutoff_hz = 400;
  EXPECT_NE(refused(s).find("torque_cutoff_hz"), std::string::npos);
  s = {};
  s.isometric.contraction_s = 0.2;
  EXPECT_NE(refused(s).find("contraction_s"), std::string::npos);
  s = {};
  s.kind = ActiveKind::isokinetic;
  EXPECT_EQ(refused(s), "accepted");
  s.isokinetic.speed_rad_s = 45 * kDeg;
  EXPECT_NE(refused(s).find("speed_deg_s"), std::string::npos);
  s.isokinetic.speed_rad_s = 25 * kDeg;
  s.isokinetic.positive_rad = 5 * kDeg;
  s.isokinetic.negative_rad = 5 * kDeg;
  const std::string short_range = refused(s);
  EXPECT_NE(short_range.find("too short"), std::string::npos) << short_range;
  s = {};
  s.kind = ActiveKind::isokinetic;
  s.isokinetic.negative_rad = 60 * kDeg;
  const std::string beyond = refused(s);
  EXPECT_NE(beyond.find("negative_deg"), std::string::npos) << beyond;
  EXPECT_NE(beyond.find("dorsiflexion"), std::string::npos) << beyond;
}

/// A rigid device and a patient: the legs hold −(effort) + a constant offset, the foot is
/// where it is commanded.
struct ProgramRun {
  std::vector<ActiveResult> results;
  std::vector<MotionState> setpoints;
  std::vector<ActivePhase> phases;
  bool not_at_rest = false;
};

template <typename Effort>
ProgramRun run_program(const ActiveProgram& program, Effort effort, bool count = false,
                       std::size_t* allocations = nullptr) {
  ActiveMotion m(program);
  ProgramRun r;
  r.results.reserve(64);
  r.setpoints.reserve(200000);
  r.phases.reserve(200000);
  MotionState last;
  double t = 0.0;
  test::AllocationScope scope;
  std::size_t before = 0;
  while (!m.done() && t < 600.0) {
    Vec3 pose = Vec3::Zero();
    pose[program.axis()] = last.angle;
    const Vec3 held = Vec3(0.7, -0.2, 0.1) - Vec3(effort(t, m), 0, 0);
    const std::size_t a = scope.allocations();
    const ActiveMotion::Output out = m.step({kDt, pose, held, last.omega, 0.1});
    if (count) before += scope.allocations() - a;
    last = out.setpoint;
    if (out.result_ready) r.results.push_back(out.result);
    r.setpoints.push_back(out.setpoint);
    r.phases.push_back(m.phase());
    t += kDt;
  }
  if (allocations != nullptr) *allocations = before;
  r.not_at_rest = m.not_at_rest();
  return r;
}

TEST(ActiveMotion, IsometricContractionsScoreThePushInEachDirection) {
  ActiveSpec s;
  s.isometric.angle_rad = 10 * kDeg;
  s.isometric.contractions_per_direction = 2;
  s.isometric.contraction_s = 3.0;
  s.isometric.rest_s = 2.0;
  const ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
  // The patient pushes 20 N·m in the direction asked, from 0.5 s into each contraction.
  const ProgramRun r = run_program(p, [](double, const ActiveMotion& m) {
    return m.phase() == ActivePhase::contraction ? 20.0 * m.push_sign() : 0.0;
  });
  ASSERT_EQ(r.results.size(), 4U);
  for (std::size_t i = 0; i < 4; ++i) {
    const ActiveResult& c = r.results[i];
    EXPECT_EQ(c.sign, i < 2 ? 1 : -1);
    EXPECT_EQ(c.index, static_cast<int>(i % 2));
    EXPECT_NEAR(c.peak_nm, 20.0, 20.0 * 0.05) << i;
    EXPECT_GT(c.mean_nm, 17.0);
    EXPECT_GT(c.time_to_peak_s, 0.02);
    EXPECT_NEAR(c.angle_rad, 10 * kDeg, 1e-9);
    EXPECT_NEAR(c.duration_s, 3.0, 2 * kDt);
    EXPECT_FALSE(c.at_device_limit);
  }
  EXPECT_NEAR(r.setpoints.back().angle, 0.0, 1e-12) << "back at neutral";
}

// Isometric "at one or more angles" (issue 27): every contraction of every direction at each
// angle in turn, the zero taken again at each with the patient relaxed there, each result at the
// angle it was held at, within the program's duration bound.
TEST(ActiveMotion, IsometricAtSeveralAnglesContractsAtEachInTurn) {
  ActiveSpec s;
  s.isometric.angle_rad = 10 * kDeg;
  s.isometric.then_angles_rad = {-5 * kDeg, 15 * kDeg};
  s.isometric.then_angle_count = 2;
  s.isometric.contractions_per_direction = 1;
  s.isometric.contraction_s = 2.0;
  s.isometric.rest_s = 1.0;
  const ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
  const ProgramRun r = run_program(p, [](double, const ActiveMotion& m) {
    return m.phase() == ActivePhase::contraction ? 20.0 * m.push_sign() : 0.0;
  });
  ASSERT_EQ(r.results.size(), 6U);
  const double angles[] = {10, 10, -5, -5, 15, 15};
  for (std::size_t i = 0; i < 6; ++i) {
    const ActiveResult& c = r.results[i];
    EXPECT_NEAR(c.angle_rad, angles[i] * kDeg, 1e-9) << i;
    EXPECT_EQ(c.sign, i % 2 == 0 ? 1 : -1) << i;
    EXPECT_EQ(c.index, 0) << i;
    EXPECT_NEAR(c.peak_nm, 20.0, 20.0 * 0.05) << i;
    EXPECT_NEAR(c.angle_error_rad, 0.0, 1e-9) << i;
  }
  int tares = 0;
  for (std::size_t k = 1; k < r.phases.size(); ++k)
    tares += r.phases[k] == ActivePhase::tare && r.phases[k - 1] != ActivePhase::tare;
  EXPECT_EQ(tares + (r.phases.front() == ActivePhase::tare), 3) << "a zero at each angle";
  EXPECT_LT(static_cast<double>(r.phases.size()) * kDt, p.max_duration_s());
  EXPECT_NEAR(r.setpoints.back().angle, 0.0, 1e-12) << "back at neutral";
}

TEST(ActiveProgram, IsometricAnglesAreEachCheckedAndAtMostFive) {
  ActiveSpec s;
  s.isometric.then_angles_rad = {5 * kDeg, 80 * kDeg};
  s.isometric.then_angle_count = 2;
  EXPECT_NE(refused(s).find("angles_deg"), std::string::npos) << refused(s);
  s.isometric.then_angles_rad = {5 * kDeg, 6 * kDeg, 7 * kDeg, 8 * kDeg};
  s.isometric.then_angle_count = 4;
  EXPECT_EQ(refused(s), "accepted");
  s.isometric.then_angle_count = 5;
  EXPECT_NE(refused(s).find("at most 5 angles"), std::string::npos) << refused(s);
}

TEST(ActiveMotion, IsokineticStrokesRunAtTheSetSpeedWhateverThePatientDoes) {
  ActiveSpec s;
  s.kind = ActiveKind::isokinetic;
  s.isokinetic.speed_rad_s = 20 * kDeg;
  s.isokinetic.positive_rad = 20 * kDeg;
  s.isokinetic.negative_rad = 15 * kDeg;
  s.isokinetic.repetitions = 2;
  s.isokinetic.negative_stroke = Contraction::eccentric;
  const ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
  // A patient who pushes plantarflexion (+) all the time with 15 N·m: concentric on the way
  // up, eccentric (against the motion) on the way down.
  const ProgramRun r =
      run_program(p, [](double t, const ActiveMotion&) { return t > 2.0 ? 15.0 : 0.0; });
  ASSERT_EQ(r.results.size(), 4U);
  for (const ActiveResult& st : r.results) {
    EXPECT_NEAR(st.mean_speed_rad_s, 20 * kDeg, 20 * kDeg * 0.01);
    EXPECT_NEAR(st.peak_nm, 15.0, 0.75);
    // Work: 15 N·m over the 35° stroke.
    EXPECT_NEAR(st.work_j, 15.0 * 35 * kDeg, 0.05 * 15.0 * 35 * kDeg) << st.sign;
    EXPECT_GT(st.mean_power_w, 0.0);
  }
  EXPECT_EQ(r.results[0].sign, 1);
  EXPECT_EQ(r.results[1].contraction, Contraction::eccentric);
  double peak_speed = 0, peak_accel = 0;
  for (const MotionState& m : r.setpoints) {
    peak_speed = std::max(peak_speed, std::abs(m.omega));
    peak_accel = std::max(peak_accel, std::abs(m.accel));
  }
  EXPECT_LE(peak_speed, 20 * kDeg * (1 + 1e-9));
  EXPECT_LE(peak_accel, kIsokineticAccelRadS2 * (1 + 1e-9));
  EXPECT_NEAR(r.setpoints.back().angle, 0.0, 1e-12);
}

TEST(ActiveMotion, StepDoesNotAllocate) {
  ActiveSpec s;
  s.kind = ActiveKind::isokinetic;
  s.isokinetic.repetitions = 1;
  const ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
  std::size_t allocations = 1;
  const ProgramRun r = run_program(
      p,
      // Relaxed for the zero (its first window), then pushing.
      [](double t, const ActiveMotion&) { return t < 1.5 ? 0.0 : 10 * std::sin(t - 1.5); }, true,
      &allocations);
  EXPECT_EQ(allocations, 0U);
  EXPECT_EQ(r.results.size(), 2U);
  EXPECT_FALSE(r.not_at_rest);
}

TEST(ActiveMotion, APatientPushingThroughTheZeroStopsTheProgramAtNeutral) {
  // Isometric: the zero at the angle held; the patient pushes (issue 27's 12 N·m at 0.25 Hz)
  // from the start: every window is retaken, then the program goes back without a contraction.
  ActiveSpec s;
  s.isometric.angle_rad = 10 * kDeg;
  const ActiveProgram p(s, default_rom_limits(), 0.5 * kDeg, 500.0);
  const ProgramRun r = run_program(
      p, [](double t, const ActiveMotion&) { return 12.0 * std::sin(2 * kPi * 0.25 * t); });
  EXPECT_TRUE(r.results.empty());
  for (const ActivePhase ph : r.phases)
    ASSERT_NE(ph, ActivePhase::contraction);
  EXPECT_NEAR(r.setpoints.back().angle, 0.0, 1e-12) << "back at neutral";
  // The zero was tried over its windows, no longer: positioning, kTareAttempts windows, back.
  const auto tare_cycles = std::count(r.phases.begin(), r.phases.end(), ActivePhase::tare);
  EXPECT_NEAR(static_cast<double>(tare_cycles) * kDt, kTareAttempts * kTorqueTareS, 2 * kDt);
  EXPECT_TRUE(r.not_at_rest);
}

}  // namespace
}  // namespace ankle::core
