// The active programs' engine fixture (tests/control/active_engine_test.cpp,
// admittance_engine_test.cpp): the session engine on the simulated device with stiff drives and
// the engine compensating their deflection, a program loaded and started, the patient's scripted
// effort, and the results, safety events and samples of a run.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ankle/core/active_program.hpp"
#include "engine_fixture.hpp"

namespace ankle::control::test_engine {

/// What the legs hold on axis 0 at angle q against the simulated relaxed patient (their ankle's
/// passive torque) and the weight of foot and platform (sim_device.cpp: 4 kg at the ankle
/// centre, which rises and falls as the plate turns), less what they hold at neutral: the
/// resistance an assessment measures from its zero there, and the device's torque on a relaxed
/// foot less the zero an active program takes at neutral.
inline double sim_relaxed_held_nm(const core::Kinematics& kinematics, double q) {
  const sim::PatientParameters patient;
  const core::RomLimits& end = patient.end_of_range;
  constexpr double kGravity = 9.81;  // the simulator's
  auto held = [&](double a) {
    constexpr double h = 1e-6;
    core::Pose plus = core::Pose::Zero(), minus = core::Pose::Zero();
    plus[0] = a + h;
    minus[0] = a - h;
    const double dz = (kinematics.inverse(plus).ankle_center_m.z() -
                       kinematics.inverse(minus).ankle_center_m.z()) /
                      (2 * h);
    return -patient.passive_torque_nm(a, end.positive_rad(0), end.negative_rad(0)) +
           patient.mass_kg * kGravity * dz;
  };
  return held(q) - held(0.0);
}

/// The patient pushes a sinusoid of `torque_nm` at `frequency_hz` on axis 0, all the time once
/// relaxed for the zero.
inline void push_sinusoid(sim::SimDevice& device, double torque_nm, double frequency_hz) {
  std::array<sim::EffortScript, 3> e{};
  e[0].kind = sim::EffortKind::sinusoid;
  e[0].torque_nm = torque_nm;
  e[0].frequency_hz = frequency_hz;
  // Relaxed for the program's zero at each start (3 s: a move to 5° and the 1 s zero at rest).
  device.set_patient_effort(e, 3.0);
}

inline sim::SimConfig stiff_drives() {
  sim::SimConfig c;
  c.drive_stiffness_n_per_mm = sim::kDefaultDriveStiffnessNPerMm;
  return c;
}

class ActiveEngineTest : public EngineTest {
 protected:
  ActiveEngineTest() : EngineTest({}, stiff_drives(), compensating()) {}
  static EngineConfig compensating() {
    EngineConfig c;
    c.drive_stiffness_n_per_m = sim::kDefaultDriveStiffnessNPerMm * 1e3;
    return c;
  }

  /// Loads and starts `program`, collecting its results and the patient's delivered effort.
  void start(const core::ActiveProgram& program) {
    make_ready();
    samples_.clear();
    Command c;
    c.kind = CommandKind::load;
    c.id = ++next_id_;
    c.active = &program;
    c.session_id = 9;
    ASSERT_TRUE(engine_.submit(c));
    run_cycles(1);
    ASSERT_EQ(acks_.back().rejection, Rejection::none);
    rig_.device().relax_patient();  // as the daemon does at a start (a lead-in, if scripted)
    ASSERT_EQ(send(CommandKind::start), Rejection::none);
  }
  /// The patient pushes `torque_nm` on axis 0 in the direction asked, rising over 0.3 s, in
  /// every contraction: contractions of on_s, every on_s + off_s, from `start_s` on.
  void push_in_contractions(double torque_nm, double start_s, double on_s, double off_s,
                            int per_direction) {
    std::array<sim::EffortScript, 3> e{};
    e[0].kind = sim::EffortKind::contractions;
    e[0].torque_nm = torque_nm;
    e[0].start_s = start_s;
    e[0].on_s = on_s;
    e[0].off_s = off_s;
    e[0].rise_s = 0.3;
    e[0].per_direction = per_direction;
    rig_.device().set_patient_effort(e);
  }
  /// The patient pushes up to `torque_nm` on axis 0, rising over `rise_s`.
  void push_ramp(double torque_nm, double start_s, double rise_s) {
    std::array<sim::EffortScript, 3> e{};
    e[0].kind = sim::EffortKind::ramp;
    e[0].torque_nm = torque_nm;
    e[0].start_s = start_s;
    e[0].rise_s = rise_s;
    rig_.device().set_patient_effort(e);
  }
  /// The time the program's `phase` first began, on the device's clock (the samples' t_s).
  [[nodiscard]] double first(core::ActivePhase phase) const {
    for (const TelemetrySample& s : samples_)
      if (s.active && s.active_phase == phase) return s.t_s;
    return -1.0;
  }
};

/// An active program run cycle by cycle, with the patient's delivered effort.
class ActiveResults : public ActiveEngineTest {
 protected:
  void run_program(double timeout_s) {
    for (double t = 0; t < timeout_s; t += kCycle) {
      one_cycle(true);
      if (is_terminal(last_.state)) break;
    }
  }
  /// One loop cycle; with `device_answers` false the simulated device is not stepped (it
  /// answers late, as its thread does on a loaded machine: all at once in its next step).
  void one_cycle(bool device_answers) {
    const double now = rig_.advance(kCycle);
    engine_.cycle(now);
    if (device_answers) rig_.step_device();
    drain();
    effort_.push_back(rig_.device().patient_effort_nm()[0]);
    effort_t_.push_back(now);
  }
  /// Starts `program` and runs it until the patient moves the foot; that time (device clock),
  /// or −1 if it never came.
  double until_interactive(const core::ActiveProgram& program) {
    start(program);
    for (int k = 0; k < 20000 && first(core::ActivePhase::interactive) < 0; ++k)
      run_program(kCycle);
    return first(core::ActivePhase::interactive);
  }
  /// The first stop of a drive running away: a runaway, or the speed or tracking bound the
  /// drift passes first (its time, or −1).
  [[nodiscard]] double first_runaway_stop_s() const {
    for (const safety::SafetyEvent& e : safety_)
      if (e.kind == safety::Hazard::runaway || e.kind == safety::Hazard::speed_exceeded ||
          e.kind == safety::Hazard::tracking_error)
        return e.t_s;
    return -1.0;
  }
  /// The largest effort the simulated patient delivered in [t0, t1] in direction `sign`.
  [[nodiscard]] double delivered_peak(double t0, double t1, int sign) const {
    double peak = 0.0;
    for (std::size_t i = 0; i < effort_.size(); ++i)
      if (effort_t_[i] >= t0 && effort_t_[i] <= t1) peak = std::max(peak, sign * effort_[i]);
    return peak;
  }
  /// What stopped a program that should not have stopped: shown with the failure.
  void TearDown() override {
    for (const safety::SafetyEvent& e : safety_)
      if (e.kind != safety::Hazard::restart)
        std::printf(
            "safety event %s value %g limit %g at %g s leg %d (cycle %g ms, speed %g, commanded "
            "%g, accel %g, expected %g, force %g)\n",
            std::string(safety::to_string(e.kind)).c_str(), e.value, e.limit, e.t_s, e.leg,
            e.inputs.cycle_s * 1e3, e.inputs.measured_rate_rad_s, e.inputs.commanded_rate_rad_s,
            e.inputs.measured_accel_rad_s2, e.inputs.expected_accel_rad_s2, e.inputs.force_n);
  }
  std::vector<double> effort_, effort_t_;
};

/// Each admittance mode's settings for the safety tests: a 3 N·m resistance for 8 s, a plan of
/// three short cycles, attempts of 4 s.
inline core::ActiveSpec admittance_spec(core::ActiveKind kind) {
  core::ActiveSpec s;
  s.kind = kind;
  s.torque_limit_nm = 60.0;
  s.isotonic.resist_nm = 3.0;
  s.isotonic.duration_s = 8.0;
  s.assist.plan = short_plan(3);
  s.rom.attempt_s = 4.0;
  return s;
}

/// Active range towards plantarflexion only, `attempt_s` long, within the default limits.
inline core::ActiveSpec active_rom_one_way(double attempt_s) {
  core::ActiveSpec s;
  s.kind = core::ActiveKind::active_rom;
  s.torque_limit_nm = 60.0;
  s.rom.attempt_s = attempt_s;
  s.rom.directions = core::AssessmentDirections::positive;
  return s;
}

/// The admittance modes, for a test suite parameterised on them, and their names.
inline auto admittance_kinds() {
  return ::testing::Values(core::ActiveKind::isotonic, core::ActiveKind::assist_as_needed,
                           core::ActiveKind::active_rom);
}
inline std::string kind_name(const ::testing::TestParamInfo<core::ActiveKind>& info) {
  return std::string(core::to_string(info.param));
}

}  // namespace ankle::control::test_engine
