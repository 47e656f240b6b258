// The admittance modes run by the session engine on the simulated device (CAN, stiff drives,
// load cells, a patient who pushes; the passive curve of their ankle as an assessment would
// give it): isotonic moves at the virtual dynamics' speed for the simulated push within 10 % and
// holds still within its dead band; assist-as-needed completes its plan with no effort within
// its duration + 10 % tracking within 1°, and reports the patient's share of the positive work
// within 10 % of what the simulation did; active ROM reports how far the patient got each way.
#include <gtest/gtest.h>

#include "active_fixture.hpp"
#include "figures.hpp"

namespace ankle::control::test_engine {
namespace {

/// The simulated ankle's passive curve on axis 0, as an assessment would have measured it: the
/// legs' torque from its zero at neutral, the weight of foot and platform included. Without the
/// weight (the ankle's own torque alone, as before) the estimate's error was 2.6 N·m/rad, and
/// with no effort the patient's share read 0.28.
core::PassiveTorqueCurve sim_passive_curve() {
  const core::Kinematics kinematics(core::Geometry::paper_default());
  const sim::PatientParameters patient;
  const core::RomLimits& end = patient.end_of_range;
  std::array<std::vector<core::PassivePoint>, 2> curves;
  for (int d = 0; d < 2; ++d) {
    const double sign = d == 0 ? 1.0 : -1.0;
    const double last = d == 0 ? end.positive_rad(0) : end.negative_rad(0);
    for (double q = 0.0; q <= last; q += 0.25 * kDeg)
      curves[static_cast<std::size_t>(d)].push_back(
          {q, sign * sim_relaxed_held_nm(kinematics, sign * q)});
  }
  return core::PassiveTorqueCurve(0, curves[0], curves[1]);
}

class AdmittanceEngine : public ActiveResults {
 protected:
  /// Runs until the program is in its interactive phase; returns the device time then.
  double until_interactive() {
    for (int k = 0; k < 20000 && first(core::ActivePhase::interactive) < 0; ++k)
      run_program(kCycle);
    return first(core::ActivePhase::interactive);
  }
  /// The patient pushes ±torque_nm on axis 0, on_s on, off_s off, alternating each time.
  void alternate(double torque_nm, double start_s, double on_s, double off_s) {
    push_in_contractions(torque_nm, start_s, on_s, off_s, 1);
  }
};

TEST_F(AdmittanceEngine, IsotonicMovesAtTheVirtualDynamicsSpeedForThePushWithin10Percent) {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::isotonic;
  spec.isotonic.dynamics = {0.5, 20.0};
  spec.isotonic.resist_nm = 4.0;
  spec.isotonic.positive_rad = 20.0 * kDeg;
  spec.isotonic.negative_rad = 15.0 * kDeg;
  spec.isotonic.repetitions = 2;
  spec.isotonic.duration_s = 30.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle,
                                    sim_passive_curve());
  start(program);
  const double t0 = until_interactive();
  ASSERT_GT(t0, 0.0);
  alternate(10.0, t0 + 0.5, 2.5, 1.0);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  ASSERT_GE(results_.size(), 4U);
  // The prediction for the simulated push: B·ω = τ − τ_resist.
  const double predicted = (10.0 - 4.0) / 20.0;
  double worst = 0.0;
  for (const core::ActiveResult& r : results_) {
    worst = std::max(worst, std::abs(r.mean_speed_rad_s - predicted) / predicted);
    EXPECT_EQ(r.kind, core::ActiveKind::isotonic);
    EXPECT_NEAR(r.mean_speed_rad_s, predicted, 0.1 * predicted)
        << "stroke " << r.index << " sign " << r.sign;
    EXPECT_NEAR(r.predicted_speed_rad_s, predicted, 0.1 * predicted);
    EXPECT_GT(r.work_j, 0.0);
    EXPECT_FALSE(r.passivity_stop);
  }
  EXPECT_NEAR(results_[0].angle_rad, 20.0 * kDeg, 0.5 * kDeg) << "the wall reached";
  record_figure("isotonic_worst_speed_error_percent", 100.0 * worst);
}

TEST_F(AdmittanceEngine, IsotonicHoldsTheFootStillWithinTheDeadBand) {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::isotonic;
  spec.isotonic.resist_nm = 6.0;
  spec.isotonic.duration_s = 5.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle,
                                    sim_passive_curve());
  start(program);
  const double t0 = until_interactive();
  push_ramp(4.0, t0 + 0.2, 0.5);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  EXPECT_TRUE(results_.empty());
  for (const TelemetrySample& s : samples_)
    if (s.active && s.active_phase == core::ActivePhase::interactive)
      EXPECT_LT(std::abs(s.measured_pose_rad[0]), 0.2 * kDeg);
}

core::ActiveSpec assist_spec() {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::assist_as_needed;
  spec.assist.plan = short_plan(2);
  return spec;
}

TEST_F(AdmittanceEngine, AssistAsNeededWithNoEffortCompletesThePlanTrackingWithin1Degree) {
  const core::ActiveProgram program(assist_spec(), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle, sim_passive_curve());
  start(program);
  const double t0 = until_interactive();
  ASSERT_GT(t0, 0.0);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  ASSERT_EQ(results_.size(), 2U);
  double took = 0.0, worst_error_rad = 0.0;
  for (const core::ActiveResult& r : results_) {
    EXPECT_LE(r.angle_error_rad, 1.0 * kDeg) << "cycle " << r.index;
    worst_error_rad = std::max(worst_error_rad, r.angle_error_rad);
    std::printf("no effort, cycle %d: patient's work %.3f J, the device's %.3f J\n", r.index,
                r.work_j, r.robot_work_j);
    EXPECT_GT(r.stiffness_max_nm_rad, 0.0);
    EXPECT_GT(r.robot_work_j, 0.1) << "the device moved the foot";
    EXPECT_LE(r.patient_share, 0.05) << "stated: with no effort the share is at most 0.05";
    took += r.duration_s;
  }
  EXPECT_LE(took, 1.1 * program.plan()->duration_s());
  record_figure("assist_no_effort_duration_over_plan", took / program.plan()->duration_s());
  record_figure("assist_no_effort_worst_tracking_error_deg", worst_error_rad / kDeg);
}

TEST_F(AdmittanceEngine, AssistAsNeededReportsThePatientsShareWithin10PercentOfTheSimulated) {
  const core::ActiveProgram program(assist_spec(), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle, sim_passive_curve());
  start(program);
  const double t0 = until_interactive();
  push_ramp(3.0, t0, 0.3);  // a steady push towards plantarflexion
  const std::size_t from = samples_.size();
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  ASSERT_EQ(results_.size(), 2U);
  // What the simulation did: the patient's positive work and the device's (its torque on the
  // foot less its zero at neutral = what it holds against the relaxed foot − the effort), over
  // the interactive phase.
  double theirs = 0.0, device = 0.0;
  for (std::size_t i = from; i + 1 < samples_.size(); ++i) {
    const TelemetrySample& s = samples_[i];
    if (!(s.active && s.active_phase == core::ActivePhase::interactive)) continue;
    const double q = s.measured_pose_rad[0];
    const double w = s.measured_rate_rad_s[0];
    const auto at = std::lower_bound(effort_t_.begin(), effort_t_.end(), s.t_s - 1e-9);
    if (at == effort_t_.end()) continue;
    const double effort = effort_[static_cast<std::size_t>(at - effort_t_.begin())];
    theirs += std::max(0.0, effort * w) * kCycle;
    device += std::max(0.0, (sim_relaxed_held_nm(kinematics_, q) - effort) * w) * kCycle;
  }
  const double simulated = theirs / (theirs + device);
  double measured_theirs = 0.0, measured_device = 0.0;
  for (const core::ActiveResult& r : results_) {
    measured_theirs += r.work_j;
    measured_device += r.robot_work_j;
    EXPECT_LE(r.stiffness_min_nm_rad, r.stiffness_max_nm_rad);
  }
  // K over time: lowered while the patient leads (towards plantarflexion, with the push), and
  // raised again while they fall behind (back towards dorsiflexion, against it).
  double lowest = 1e9, highest_after = 0.0;
  for (std::size_t i = from; i < samples_.size(); ++i) {
    const TelemetrySample& s = samples_[i];
    if (!(s.active && s.active_phase == core::ActivePhase::interactive)) continue;
    if (s.active_stiffness_nm_rad < lowest) {
      lowest = s.active_stiffness_nm_rad;
      highest_after = lowest;
    }
    highest_after = std::max(highest_after, s.active_stiffness_nm_rad);
  }
  const core::AssistSpec& a = program.spec().assist;
  std::printf("stiffness: lowest %.0f, highest after it %.0f N·m/rad\n", lowest, highest_after);
  EXPECT_LT(lowest, 0.5 * a.max_stiffness_nm_rad) << "K lowered while the patient leads";
  EXPECT_GT(highest_after, lowest + 0.25 * (a.max_stiffness_nm_rad - a.min_stiffness_nm_rad))
      << "K raised again while the patient falls behind";
  const double measured = measured_theirs / (measured_theirs + measured_device);
  std::printf("patient's share: measured %.3f, simulated %.3f\n", measured, simulated);
  EXPECT_GT(simulated, 0.2);
  EXPECT_NEAR(measured, simulated, 0.1 * simulated);
  record_figure("assist_share_measured", measured);
  record_figure("assist_share_simulated", simulated);
  record_figure("assist_share_error_percent", 100.0 * std::abs(measured - simulated) / simulated);
}

TEST_F(AdmittanceEngine, ActiveRomReportsHowFarThePatientGotEachWayBesideThePassiveRom) {
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::active_rom;
  spec.rom.attempt_s = 4.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle,
                                    sim_passive_curve());
  start(program);
  const double t0 = until_interactive();
  alternate(6.0, t0, 3.0, 1.0);  // +6 N·m for 3 s, rest, −6 N·m for 3 s
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  ASSERT_EQ(results_.size(), 2U);
  // A 6 N·m push against the relaxed ankle (8 N·m/rad) goes to the wall (the ROM less 1.5°).
  const core::RomLimits rom = core::default_rom_limits();
  EXPECT_EQ(results_[0].sign, 1);
  EXPECT_NEAR(results_[0].angle_rad, program.admittance().wall_positive_rad, 0.5 * kDeg);
  EXPECT_NEAR(results_[0].passive_rom_rad, rom.positive_rad(0), 1e-9);
  EXPECT_EQ(results_[1].sign, -1);
  EXPECT_NEAR(results_[1].angle_rad, -program.admittance().wall_negative_rad, 0.5 * kDeg);
  for (const core::ActiveResult& r : results_)
    EXPECT_FALSE(r.passivity_stop);
}

}  // namespace
}  // namespace ankle::control::test_engine
