// The simulated patient's voluntary effort (patient_effort.hpp) and what the device makes of it
// (sim_device.hpp): each script's shape, its bounds refused naming the field, the same seed the
// same bursts, and no effort leaving the drives rigid as before.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "ankle/sim/patient_effort.hpp"
#include "ankle/sim/sim_device.hpp"

namespace ankle::sim {
namespace {

std::array<EffortScript, 3> on_alpha(const EffortScript& s) {
  std::array<EffortScript, 3> a{};
  a[0] = s;
  return a;
}

TEST(SimPatient, EachScriptHasItsShape) {
  EffortScript s;
  s.kind = EffortKind::constant;
  s.torque_nm = 12.0;
  s.start_s = 1.0;
  const PatientEffort constant(on_alpha(s));
  EXPECT_EQ(constant.torque_nm(0.5)[0], 0.0);
  EXPECT_EQ(constant.torque_nm(1.5)[0], 12.0);
  EXPECT_EQ(constant.torque_nm(1.5)[1], 0.0);

  s.kind = EffortKind::ramp;
  s.rise_s = 2.0;
  s.fatigue_per_s = 0.1;
  const PatientEffort ramp(on_alpha(s));
  EXPECT_NEAR(ramp.torque_nm(2.0)[0], 6.0, 1e-9);   // half-way up the cosine
  EXPECT_NEAR(ramp.torque_nm(3.0)[0], 12.0, 1e-9);  // at the maximum
  EXPECT_NEAR(ramp.torque_nm(5.0)[0], 9.6, 1e-9);   // 2 s of 10 %/s fatigue
  EXPECT_NEAR(ramp.torque_nm(30.0)[0], 2.4, 1e-9);  // never below 20 %

  s = {};
  s.kind = EffortKind::sinusoid;
  s.torque_nm = 10.0;
  s.frequency_hz = 0.5;
  const PatientEffort sine(on_alpha(s));
  EXPECT_NEAR(sine.torque_nm(0.5)[0], 10.0, 1e-9);
  EXPECT_NEAR(sine.torque_nm(1.5)[0], -10.0, 1e-9);

  s = {};
  s.kind = EffortKind::contractions;
  s.torque_nm = 20.0;
  s.on_s = 3.0;
  s.off_s = 2.0;
  s.rise_s = 0.5;
  s.per_direction = 2;
  const PatientEffort count(on_alpha(s));
  EXPECT_NEAR(count.torque_nm(1.5)[0], 20.0, 1e-9);    // first, pushing +
  EXPECT_NEAR(count.torque_nm(4.0)[0], 0.0, 1e-9);     // resting
  EXPECT_NEAR(count.torque_nm(6.5)[0], 20.0, 1e-9);    // second, still +
  EXPECT_NEAR(count.torque_nm(11.5)[0], -20.0, 1e-9);  // third: the other direction
}

TEST(SimPatient, BurstsAreSeededAndBounded) {
  EffortScript s;
  s.kind = EffortKind::bursts;
  s.torque_nm = 25.0;
  s.on_s = 0.5;
  s.rise_s = 0.1;
  s.bursts_per_s = 1.0;
  s.seed = 5;
  const PatientEffort a(on_alpha(s)), b(on_alpha(s));
  s.seed = 6;
  const PatientEffort c(on_alpha(s));
  int differs = 0, nonzero = 0;
  for (double t = 0; t < 60.0; t += 0.01) {
    ASSERT_EQ(a.torque_nm(t)[0], b.torque_nm(t)[0]);
    ASSERT_LE(std::abs(a.torque_nm(t)[0]), 25.0 + 1e-9);
    differs += a.torque_nm(t)[0] != c.torque_nm(t)[0];
    nonzero += a.torque_nm(t)[0] != 0.0;
  }
  EXPECT_GT(differs, 100);
  // About half the time in a burst at one 0.5 s burst a second.
  EXPECT_GT(nonzero, 1500);
  EXPECT_LT(nonzero, 4500);
}

TEST(SimPatient, ScriptsOutOfBoundsAreRefusedNamingTheField) {
  auto refused = [](EffortScript s) -> std::string {
    try {
      PatientEffort e(on_alpha(s));
      return "accepted";
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
  };
  EffortScript s;
  s.kind = EffortKind::constant;
  s.torque_nm = 200.0;
  EXPECT_NE(refused(s).find("torque_nm"), std::string::npos);
  s = {};
  s.frequency_hz = 0.0;
  EXPECT_NE(refused(s).find("frequency_hz"), std::string::npos);
  s = {};
  s.on_s = 0.0;
  EXPECT_NE(refused(s).find("on_s"), std::string::npos);
  EXPECT_EQ(effort_kind_from_string("bursts"), EffortKind::bursts);
  EXPECT_FALSE(effort_kind_from_string("push").has_value());
}

TEST(SimPatient, ALeadInRelaxesThePatientAtEachStartThenTheScriptBeginsAnew) {
  EffortScript s;
  s.kind = EffortKind::sinusoid;
  s.torque_nm = 12.0;
  s.frequency_hz = 0.25;
  PatientEffort e(on_alpha(s), 2.0);
  EXPECT_EQ(e.rest_s(), 2.0);
  EXPECT_EQ(e.torque_nm(1.9)[0], 0.0) << "relaxed from power-on";
  EXPECT_NEAR(e.torque_nm(3.0)[0], 12.0, 1e-9) << "then the sinusoid from its start";
  const double pushing = e.torque_nm(10.5)[0];
  ASSERT_GT(std::abs(pushing), 1.0);
  e.relax_from(10.5);  // a session starts: the patient lets go smoothly, then rests
  EXPECT_NEAR(e.torque_nm(10.5)[0], pushing, 1e-12) << "no step at the start";
  double t_prev = 10.5, prev = pushing, fastest = 0.0;
  for (double t = 10.501; t < 10.5 + PatientEffort::kLetGoS; t += 0.001) {
    fastest = std::max(fastest, std::abs(e.torque_nm(t)[0] - prev) / (t - t_prev));
    prev = e.torque_nm(t)[0];
    t_prev = t;
  }
  EXPECT_LT(fastest, 60.0) << "no spasm (the supervisor's 300 N·m/s by default)";
  for (const double t : {10.5 + PatientEffort::kLetGoS, 11.5, 12.49})
    EXPECT_EQ(e.torque_nm(t)[0], 0.0) << t;
  EXPECT_NEAR(e.torque_nm(13.0)[0], 12.0 * std::sin(2.0 * 3.141592653589793 * 0.25 * 0.5), 1e-9);
  // Without a lead-in a start changes nothing (the scripts keep the device's clock).
  PatientEffort always(on_alpha(s));
  const double before = always.torque_nm(11.0)[0];
  always.relax_from(10.0);
  EXPECT_EQ(always.torque_nm(11.0)[0], before);
  EXPECT_NE(before, 0.0);
  // Its bounds, named.
  try {
    PatientEffort(on_alpha(s), 61.0);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& x) {
    EXPECT_NE(std::string(x.what()).find("rest_s"), std::string::npos) << x.what();
  }
  // SimDevice::relax_patient() at a start: tests/control/active_pushing_test.cpp's patients.
}

TEST(SimPatient, NoEffortKeepsTheDrivesRigidAndEffortGivesThemTheirStatedStiffness) {
  SimConfig passive;
  EXPECT_EQ(drive_stiffness_n_per_mm(passive), 0.0);
  EXPECT_EQ(SimDevice(passive).drive_stiffness_n_per_mm(), 0.0);
  SimConfig pushing;
  pushing.patient.effort[0].kind = EffortKind::constant;
  pushing.patient.effort[0].torque_nm = 5.0;
  EXPECT_EQ(drive_stiffness_n_per_mm(pushing), kDefaultDriveStiffnessNPerMm);
  pushing.drive_stiffness_n_per_mm = 250.0;
  EXPECT_EQ(SimDevice(pushing).drive_stiffness_n_per_mm(), 250.0);
  pushing.drive_stiffness_n_per_mm = -1.0;
  EXPECT_THROW(SimDevice{pushing}, std::invalid_argument);
}

}  // namespace
}  // namespace ankle::sim
