// The torque's zero is taken only at rest (core/patient_torque.hpp, docs/training-modes.md, "The
// zero at rest"): a window in which the patient pushed or the foot moved is retaken, a patient
// pushing through every window fails the zero, and none of it allocates.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "ankle/core/kinematics.hpp"
#include "ankle/core/patient_torque.hpp"
#include "ankle/core/units.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::core {
namespace {

constexpr double kRateHz = 500.0;
const Vec3 kRestNm(0.8, -0.3, 0.1);  // the foot's weight and the cells' offsets

/// The legs' torque against a patient pushing `push_nm` on plantar-/dorsiflexion, with the
/// cells' noise (a few hundredths of a N·m, deterministic).
Vec3 held_against(double push_nm, int k) {
  return kRestNm + Vec3(-push_nm + 0.02 * std::sin(1.7 * k), 0.01 * std::cos(2.3 * k), 0.0);
}

/// issue 27's patient: 12 N·m at 0.25 Hz, from `phase_rad`.
double sinusoid_nm(int k, double phase_rad) {
  return 12.0 * std::sin(2.0 * kPi * 0.25 * k / kRateHz + phase_rad);
}

int window_samples() {
  return static_cast<int>(kTorqueTareS * kRateHz);
}

TEST(TorqueZeroAtRest, ARelaxedPatientIsZeroedInTheFirstWindow) {
  PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
  for (int k = 0; k < window_samples(); ++k) {
    ASSERT_FALSE(est.tared()) << k;
    est.step(Pose::Zero(), held_against(0.0, k));
  }
  ASSERT_TRUE(est.tared());
  EXPECT_EQ(est.tare_attempt(), 1);
  EXPECT_FALSE(est.tare_failed());
  EXPECT_NEAR((est.offset_nm() - kRestNm).norm(), 0.0, 1e-3);
}

TEST(TorqueZeroAtRest, APushDuringTheFirstWindowIsRetakenAndThePeaksAreThePatients) {
  PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
  int k = 0;
  // The first window the patient still pushes (issue 27's sinusoid), then relaxes.
  for (; k < window_samples(); ++k)
    est.step(Pose::Zero(), held_against(sinusoid_nm(k, 0.0), k));
  ASSERT_FALSE(est.tared()) << "a push of 12 N·m is no rest";
  ASSERT_FALSE(est.tare_failed());
  for (; k < 2 * window_samples(); ++k)
    est.step(Pose::Zero(), held_against(0.0, k));
  ASSERT_TRUE(est.tared());
  EXPECT_EQ(est.tare_attempt(), 2);
  EXPECT_NEAR((est.offset_nm() - kRestNm).norm(), 0.0, 1e-3);
  // Then a 12 N·m push reads as 12 N·m (the old zero, the first window's mean, read 12 ± 7).
  for (int j = 0; j < 500; ++j, ++k)
    est.step(Pose::Zero(), held_against(12.0, k));
  EXPECT_NEAR(est.filtered_nm()[0], 12.0, 0.05 * 12.0);
}

TEST(TorqueZeroAtRest, APatientPushingThroughEveryWindowFailsTheZeroAtAnyPhase) {
  // Whatever the phase the windows start at, even one centred on the sinusoid's peak (where it
  // changes least), 12 N·m at 0.25 Hz is never taken for rest.
  for (int degrees = 0; degrees < 360; degrees += 5) {
    const double phase = deg_to_rad(degrees);
    PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
    int k = 0;
    for (; k < kTareAttempts * window_samples(); ++k) {
      ASSERT_FALSE(est.tared()) << degrees << "° at " << k;
      est.step(Pose::Zero(), held_against(sinusoid_nm(k, phase), k));
    }
    ASSERT_TRUE(est.tare_failed()) << degrees << "°";
    EXPECT_EQ(est.tare_attempt(), kTareAttempts);
    // No zero: the estimate stays zero, whatever the patient does after.
    for (int j = 0; j < 100; ++j, ++k)
      EXPECT_EQ(est.step(Pose::Zero(), held_against(20.0, k)), Vec3::Zero());
    est.restart();  // a new session tries again
    EXPECT_FALSE(est.tare_failed());
    EXPECT_EQ(est.tare_attempt(), 1);
  }
}

TEST(TorqueZeroAtRest, TheBoundsAreTheStatedOnes) {
  // A push varying by just under the spread bound over the window is rest; just over is not.
  for (const double spread : {0.99 * kRestSpreadNm, 1.01 * kRestSpreadNm}) {
    PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
    for (int k = 0; k < window_samples(); ++k)
      est.step(Pose::Zero(), kRestNm + Vec3(spread * k / (window_samples() - 1), 0.0, 0.0));
    EXPECT_EQ(est.tared(), spread < kRestSpreadNm) << spread;
  }
  // So with the foot: moving by just under 0.2° on an axis is still, by just over it is not.
  for (const double motion : {0.99 * kRestMotionRad, 1.01 * kRestMotionRad}) {
    PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
    for (int k = 0; k < window_samples(); ++k)
      est.step(Pose(0.0, motion * k / (window_samples() - 1), 0.0), kRestNm);
    EXPECT_EQ(est.tared(), motion < kRestMotionRad) << motion;
  }
}

TEST(TorqueZeroAtRest, SettingsWithoutARestBoundAreRefused) {
  TorqueEstimateSettings s;
  s.rest_spread_nm = 0.0;
  EXPECT_THROW(PatientTorqueEstimator(s, kRateHz, PassiveTorqueCurve{}), std::invalid_argument);
  s = {};
  s.rest_motion_rad = -1.0;
  EXPECT_THROW(PatientTorqueEstimator(s, kRateHz, PassiveTorqueCurve{}), std::invalid_argument);
  s = {};
  s.tare_attempts = 0;
  EXPECT_THROW(PatientTorqueEstimator(s, kRateHz, PassiveTorqueCurve{}), std::invalid_argument);
}

TEST(TorqueZeroAtRest, RetakingAndFailingDoNotAllocate) {
  PatientTorqueEstimator est({}, kRateHz, PassiveTorqueCurve{});
  test::AllocationScope scope;
  for (int k = 0; k < (kTareAttempts + 1) * window_samples(); ++k)
    (void)est.step(Pose::Zero(), held_against(sinusoid_nm(k, 0.3), k));
  est.restart();
  for (int k = 0; k < 2 * window_samples(); ++k)
    (void)est.step(Pose::Zero(), held_against(k < window_samples() ? sinusoid_nm(k, 1.0) : 0.0, k));
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_TRUE(est.tared());
}

}  // namespace
}  // namespace ankle::core
