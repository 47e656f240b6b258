// Active programs run by the session engine on the simulated device (CAN, servos with their
// position-loop stiffness, load cells, a patient who pushes): isometric holds its angle within
// 0.3° at a 20 N·m push and measures the push's peak within 5 %; isokinetic keeps its speed
// within 5 % outside the ramps whatever the patient does; a patient stronger than the device is
// reported at the device's limit; the supervisor's active bounds stop on a torque past the
// patient's bound, a spasm, a runaway and the virtual walls, within their stated latencies.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "active_fixture.hpp"
#include "ankle/core/active_program.hpp"
#include "figures.hpp"

namespace ankle::control::test_engine {
namespace {

core::ActiveSpec isometric_spec(double angle_deg = 10.0) {
  core::ActiveSpec s;
  s.kind = core::ActiveKind::isometric;
  s.isometric.angle_rad = angle_deg * kDeg;
  s.isometric.contractions_per_direction = 2;
  s.isometric.contraction_s = 3.0;
  s.isometric.rest_s = 2.0;
  s.torque_limit_nm = 60.0;
  return s;
}

core::ActiveSpec isokinetic_spec(double speed_deg_s = 20.0) {
  core::ActiveSpec s;
  s.kind = core::ActiveKind::isokinetic;
  s.isokinetic.speed_rad_s = speed_deg_s * kDeg;
  s.isokinetic.positive_rad = 20.0 * kDeg;
  s.isokinetic.negative_rad = 15.0 * kDeg;
  s.isokinetic.repetitions = 2;
  s.isokinetic.rest_s = 0.5;
  s.torque_limit_nm = 60.0;
  return s;
}

TEST_F(ActiveResults, IsometricHoldsTheAngleAtA20NmPushAndMeasuresThePeakWithin5Percent) {
  const core::ActiveProgram program(isometric_spec(10.0), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  // Find the first contraction's start: run until the program is in it.
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  const double t0 = first(core::ActivePhase::contraction);
  ASSERT_GT(t0, 0.0) << "the program reached its first contraction";
  // The patient follows the count: 3 s on, 2 s rest, two per direction.
  push_in_contractions(20.0, t0 + 0.2, 2.6, 2.4, 2);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed) << "no stop on a push within the bounds";
  ASSERT_EQ(results_.size(), 4U);
  double worst_angle_rad = 0.0, worst_peak_share = 0.0;
  for (std::size_t i = 0; i < results_.size(); ++i) {
    const core::ActiveResult& r = results_[i];
    worst_angle_rad = std::max(worst_angle_rad, r.angle_error_rad);
    EXPECT_EQ(r.sign, i < 2 ? 1 : -1);
    EXPECT_LE(r.angle_error_rad, 0.3 * kDeg) << "contraction " << i;
    EXPECT_NEAR(r.angle_rad, 10.0 * kDeg, 0.3 * kDeg);
    EXPECT_FALSE(r.at_device_limit);
  }
  // Each contraction's window on the device's clock: [t0 + i·5 s, + 3 s].
  for (std::size_t i = 0; i < results_.size(); ++i) {
    const double start_s = t0 + static_cast<double>(i) * 5.0;
    const double simulated = delivered_peak(start_s, start_s + 3.0, results_[i].sign);
    EXPECT_NEAR(simulated, 20.0, 0.01) << "the patient pushed 20 N·m";
    EXPECT_NEAR(results_[i].peak_nm, simulated, 0.05 * simulated) << "contraction " << i;
    worst_peak_share =
        std::max(worst_peak_share, std::abs(results_[i].peak_nm - simulated) / simulated);
  }
  EXPECT_GT(rig_.device().drive_stiffness_n_per_mm(), 0.0);
  record_figure("isometric_worst_angle_error_deg", worst_angle_rad / kDeg);
  record_figure("isometric_worst_peak_error_percent", 100.0 * worst_peak_share);
}

TEST_F(ActiveResults, IsokineticKeepsTheSetSpeedWithin5PercentWhateverThePatientDoes) {
  const core::ActiveProgram program(isokinetic_spec(20.0), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  // A patient who pushes and lets go in bursts of up to 25 N·m in either direction.
  std::array<sim::EffortScript, 3> e{};
  e[0].kind = sim::EffortKind::bursts;
  e[0].torque_nm = 25.0;
  e[0].start_s = rig_.now_s() + 1.0;
  e[0].on_s = 0.6;
  e[0].rise_s = 0.2;
  e[0].bursts_per_s = 1.0;
  e[0].seed = 27;
  rig_.device().set_patient_effort(e);
  run_program(program.max_duration_s());
  ASSERT_EQ(last_.state, SessionState::completed);
  ASSERT_EQ(results_.size(), 4U);
  const double v = 20.0 * kDeg;
  double worst_mean = 0.0, worst_cycle = 0.0;
  for (const core::ActiveResult& r : results_) {
    EXPECT_NEAR(r.mean_speed_rad_s, v, 0.05 * v) << "stroke " << r.index << " sign " << r.sign;
    worst_mean = std::max(worst_mean, std::abs(r.mean_speed_rad_s - v) / v);
  }
  // Every cycle of the strokes outside the ramps, not only their mean.
  const double tr = program.ramp_s();
  double stroke_t0 = -1.0;
  int checked = 0, stroke = -1;
  for (const TelemetrySample& s : samples_) {
    if (!(s.active && s.active_phase == core::ActivePhase::stroke)) {
      stroke_t0 = -1.0;
      continue;
    }
    // A stroke: its repetition and direction (concentric both ways: the push is the motion's).
    const int this_stroke = 2 * s.active_index + (s.push_sign > 0 ? 0 : 1);
    if (stroke_t0 < 0 || this_stroke != stroke) stroke_t0 = s.t_s;
    stroke = this_stroke;
    const double u = s.t_s - stroke_t0;
    const double stroke_s = 35.0 * kDeg / v + tr;
    if (u < tr + 0.1 || u > stroke_s - tr) continue;  // the servo's lag after the ramp
    ASSERT_NEAR(std::abs(s.measured_rate_rad_s[0]), v, 0.05 * v) << "at " << u << " s";
    worst_cycle = std::max(worst_cycle, std::abs(std::abs(s.measured_rate_rad_s[0]) - v) / v);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
  record_figure("isokinetic_worst_stroke_speed_error_percent", 100.0 * worst_mean);
  record_figure("isokinetic_worst_cycle_speed_error_percent", 100.0 * worst_cycle);
}

TEST_F(ActiveResults, APatientStrongerThanTheDeviceIsReportedAtTheDevicesLimit) {
  core::ActiveSpec spec = isometric_spec(0.0);
  spec.isometric.directions = core::AssessmentDirections::positive;
  spec.isometric.contractions_per_direction = 1;
  spec.isometric.contraction_s = 5.0;
  spec.torque_limit_nm = 150.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  // Slowly (75 N·m/s at most: no spasm), far beyond what the legs hold.
  push_ramp(150.0, first(core::ActivePhase::contraction) + 0.2, 3.0);
  run_program(program.max_duration_s());
  ASSERT_EQ(results_.size(), 1U);
  EXPECT_TRUE(results_[0].at_device_limit);
  EXPECT_LT(results_[0].peak_nm, 150.0 * 0.9) << "the device's, not the patient's";
  for (double f : effort_)
    ASSERT_LE(std::abs(f), 150.0);
  double worst_leg = 0.0;
  for (const TelemetrySample& s : samples_)
    for (double f : s.force_n)
      worst_leg = std::max(worst_leg, std::abs(f));
  EXPECT_LT(worst_leg, 300.0) << "no leg past the force limit";
  EXPECT_FALSE(last_.latched);
}

TEST_F(ActiveResults, APushDeflectsTheLegsByTheirStiffnessAndTheEngineCompensatesIt) {
  // A second engine on the same rig is not possible; the deflection is read from the device:
  // the legs sit f/k short of the engine's commanded (compensated) targets.
  const core::ActiveProgram program(isometric_spec(0.0), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  push_ramp(20.0, first(core::ActivePhase::contraction), 0.5);
  run_program(2.0);
  const double k_n_per_m = sim::kDefaultDriveStiffnessNPerMm * 1e3;
  for (int i = 0; i < 3; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const double deflection = last_.commanded_displacement_m[s] - last_.actual_displacement_m[s];
    EXPECT_NEAR(deflection, last_.force_n[s] / k_n_per_m, 2e-6) << "leg " << i + 1;
  }
  double largest = 0.0;
  for (double f : last_.force_n)
    largest = std::max(largest, std::abs(f));
  EXPECT_GT(largest, 50.0) << "the push loads the legs";
  EXPECT_NEAR(last_.measured_pose_rad[0], 0.0, 0.05 * kDeg) << "compensated: the angle held";
}

/// The first telemetry sample's index at which `pred` holds, or −1.
template <typename Pred>
int first_sample(const std::vector<TelemetrySample>& samples, Pred pred) {
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (pred(samples[i])) return static_cast<int>(i);
  return -1;
}

TEST_F(ActiveResults, TorquePastThePatientsBoundStopsAndReleasesInTheCycleItIsMeasured) {
  core::ActiveSpec spec = isometric_spec(0.0);
  spec.torque_limit_nm = 15.0;
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  push_ramp(25.0, first(core::ActivePhase::contraction), 2.0);  // 20 N·m/s: no spasm
  run_program(5.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  const int over = first_sample(
      samples_, [](const TelemetrySample& s) { return std::abs(s.torque_nm[0]) > 15.0; });
  ASSERT_GE(over, 0);
  // The sample of the cycle that measured it is already aborted, the buckle released.
  EXPECT_EQ(samples_[static_cast<std::size_t>(over)].state, SessionState::aborted);
  EXPECT_FALSE(samples_[static_cast<std::size_t>(over)].buckle_powered);
  EXPECT_TRUE(has_event(safety::Hazard::torque_over_limit));
  EXPECT_FALSE(has_event(safety::Hazard::spasm));
}

TEST_F(ActiveResults, ASpasmStopsWithin10CyclesOfItsOnset) {
  core::ActiveSpec spec = isometric_spec(0.0);
  spec.spasm_rate_nm_s = 40.0;  // a patient whose spasms rise slowly: the sim's at 60 N·m/s
  const core::ActiveProgram program(spec, core::default_rom_limits(), 0.5 * kDeg, 1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::contraction) < 0; ++k)
    run_program(kCycle);
  const double onset = rig_.now_s() + 0.5;
  rig_.device().inject({sim::FaultKind::spasm, 1, onset});
  run_program(2.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  ASSERT_TRUE(has_event(safety::Hazard::spasm));
  double stopped_s = -1.0;
  for (const safety::SafetyEvent& e : safety_)
    if (e.kind == safety::Hazard::spasm) stopped_s = e.t_s;
  EXPECT_GT(stopped_s, onset);
  EXPECT_LE(stopped_s - onset, 10 * kCycle + 1e-9) << "stated: within 10 cycles (20 ms)";
}

TEST_F(ActiveResults, ALoadCellStuckInAStrokeStopsAsInAPassiveSession) {
  const core::ActiveProgram program(isokinetic_spec(20.0), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::stroke) < 0; ++k)
    run_program(kCycle);
  const double at = rig_.now_s() + 0.1;
  rig_.device().inject({sim::FaultKind::load_stuck, 2, at});
  run_program(3.0);
  ASSERT_EQ(last_.state, SessionState::aborted);
  ASSERT_TRUE(has_event(safety::Hazard::load_cell_stuck));
  for (const safety::SafetyEvent& e : safety_)
    if (e.kind == safety::Hazard::load_cell_stuck)  // its 0.25 s window, while moving 2 mm
      EXPECT_LE(e.t_s - at, 0.25 + 0.3) << "within its window once the leg moved 2 mm";
}

TEST_F(ActiveResults, EStopInAnActiveProgramStopsInTheNextCycle) {
  const core::ActiveProgram program(isokinetic_spec(20.0), core::default_rom_limits(), 0.5 * kDeg,
                                    1.0 / kCycle);
  start(program);
  for (int k = 0; k < 20000 && first(core::ActivePhase::stroke) < 0; ++k)
    run_program(kCycle);
  engine_.request_estop();
  run_program(2 * kCycle);
  EXPECT_EQ(last_.state, SessionState::aborted);
  EXPECT_TRUE(has_event(safety::Hazard::estop));
}

}  // namespace
}  // namespace ankle::control::test_engine
