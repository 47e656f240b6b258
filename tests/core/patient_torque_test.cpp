// The patient's torque estimate (core/patient_torque.hpp, docs/training-modes.md): Jᵀf against an
// independent virtual-work computation, the low-pass by its step response, the offset taken at
// rest, the relaxed ankle's curve taken out, and no allocation per cycle.
#include "ankle/core/patient_torque.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "ankle/core/assessment.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/units.hpp"
#include "support/alloc_counter.hpp"

namespace ankle::core {
namespace {

constexpr double kRateHz = 500.0;

/// Virtual work: the generalised force on pose axis j is Σ f_i ∂L_i/∂q_j, the derivative taken
/// by central differences of the IK's leg lengths with Richardson extrapolation (error O(h⁴)),
/// so nothing of the analytic Jacobian is used.
Vec3 virtual_work_torque(const Kinematics& kin, const Pose& pose, const Vec3& force_n) {
  Vec3 tau = Vec3::Zero();
  auto derivative = [&](int j, double h) {
    Pose plus = pose, minus = pose;
    plus[j] += h;
    minus[j] -= h;
    return Vec3((kin.leg_lengths_m(plus) - kin.leg_lengths_m(minus)) / (2.0 * h));
  };
  for (int j = 0; j < 3; ++j) {
    const double h = 1e-4;
    const Vec3 dl = (4.0 * derivative(j, h / 2.0) - derivative(j, h)) / 3.0;
    tau[j] = dl.dot(force_n);
  }
  return tau;
}

TEST(PatientTorque, LegTorqueIsTheVirtualWorkOfTheLegForcesOnSeededRandomPoses) {
  const Kinematics kin(Geometry::paper_default());
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> angle(-0.4, 0.4), force(-300.0, 300.0);
  double worst = 0.0;
  for (int k = 0; k < 500; ++k) {
    const Pose pose(angle(rng), 0.6 * angle(rng), 0.6 * angle(rng));
    const Vec3 f(force(rng), force(rng), force(rng));
    Mat3 jacobian;
    (void)kin.inverse(pose, jacobian);
    const Vec3 analytic = leg_torque_nm(jacobian, f);
    const Vec3 reference = virtual_work_torque(kin, pose, f);
    const double relative = (analytic - reference).norm() / reference.norm();
    worst = std::max(worst, relative);
    ASSERT_LT(relative, 1e-9) << "pose " << pose.transpose() << " force " << f.transpose();
  }
  // A wrong sign or a transposed Jacobian is nowhere near this.
  EXPECT_GT(worst, 0.0);
}

TEST(PatientTorque, TransposedJacobianIsCaughtByTheVirtualWorkCheck) {
  // The check above can fail: the Jacobian itself (not its transpose) gives another torque.
  const Kinematics kin(Geometry::paper_default());
  const Pose pose(0.2, 0.1, -0.05);
  const Vec3 f(120.0, -40.0, 75.0);
  Mat3 jacobian;
  (void)kin.inverse(pose, jacobian);
  const Vec3 wrong = jacobian * f;
  const Vec3 reference = virtual_work_torque(kin, pose, f);
  EXPECT_GT((wrong - reference).norm() / reference.norm(), 1e-3);
}

struct StepResponse {
  double rise_s = 0.0;       ///< 10 % to 90 %
  double overshoot = 0.0;    ///< above 1, a share
  double final_value = 0.0;  ///< after 1 s
};

StepResponse step_response(LowPass2 filter) {
  filter.reset(0.0);
  StepResponse r;
  double t10 = -1.0, t90 = -1.0, peak = 0.0, y = 0.0;
  for (int k = 0; k < static_cast<int>(kRateHz); ++k) {
    y = filter.step(1.0);
    const double t = k / kRateHz;
    if (t10 < 0 && y >= 0.1) t10 = t;
    if (t90 < 0 && y >= 0.9) t90 = t;
    peak = std::max(peak, y);
  }
  r.rise_s = t90 - t10;
  r.overshoot = peak - 1.0;
  r.final_value = y;
  return r;
}

TEST(PatientTorque, LowPassStepResponseIsAButterworths) {
  // The analogue 2nd-order Butterworth (ζ = 1/√2): 10–90 % rise 2.15/ω_c and
  // 4.3 % overshoot; the bilinear transform at 500 Hz keeps both within a sample.
  const StepResponse r = step_response(LowPass2(15.0, kRateHz));
  const double analogue_rise_s = 2.15 / (2.0 * kPi * 15.0);
  EXPECT_NEAR(r.rise_s, analogue_rise_s, 2.0 / kRateHz) << r.rise_s;
  EXPECT_NEAR(r.overshoot, 0.043, 0.004);
  EXPECT_NEAR(r.final_value, 1.0, 1e-9);
  // The cut-off sets the speed: twice the cut-off, half the rise time.
  const StepResponse fast = step_response(LowPass2(30.0, kRateHz));
  EXPECT_NEAR(fast.rise_s, r.rise_s / 2.0, 2.0 / kRateHz);
}

TEST(PatientTorque, LowPassRefusesACutoffTheRateCannotHave) {
  EXPECT_THROW(LowPass2(250.0, kRateHz), std::invalid_argument);
  EXPECT_THROW(LowPass2(0.0, kRateHz), std::invalid_argument);
  try {
    LowPass2(300.0, kRateHz);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cutoff_hz"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(LowPass2(15.0, 100.0));
}

TEST(PatientTorque, LowPassResetHoldsItsValue) {
  LowPass2 f(15.0, kRateHz);
  f.reset(7.5);
  for (int k = 0; k < 100; ++k)
    ASSERT_NEAR(f.step(7.5), 7.5, 1e-12);
}

TEST(PatientTorque, OffsetIsTakenAtRestAndThePushHasThePatientsSign) {
  PatientTorqueEstimator est({15.0, 0.1}, kRateHz, PassiveTorqueCurve{});
  const Vec3 rest(0.8, -0.3, 0.1);  // the foot's weight and the cells' offsets
  for (int k = 0; k < 50; ++k) {
    est.step(Pose::Zero(), rest);
    ASSERT_EQ(est.filtered_nm(), Vec3::Zero()) << "zero while taring";
  }
  ASSERT_TRUE(est.tared());
  EXPECT_NEAR((est.offset_nm() - rest).norm(), 0.0, 1e-12);
  // The patient pushes +10 N·m (plantarflexion): the legs hold −10 N·m against them.
  for (int k = 0; k < 500; ++k)
    est.step(Pose::Zero(), rest + Vec3(-10.0, 0.0, 0.0));
  EXPECT_NEAR(est.raw_nm()[0], 10.0, 1e-12);
  EXPECT_NEAR(est.filtered_nm()[0], 10.0, 1e-6);
  EXPECT_NEAR(est.filtered_nm()[1], 0.0, 1e-9);
  est.restart();
  EXPECT_FALSE(est.tared());
}

TEST(PatientTorque, RelaxedAnklesResistanceFromItsAssessmentIsTakenOut) {
  // An assessment's curve: resistance 0.2 N·m/° out in plantarflexion, 0.3 N·m/° in
  // dorsiflexion. A relaxed patient moved through it reads zero; a push reads as itself.
  std::vector<PassivePoint> pos, neg;
  for (int d = 1; d <= 20; ++d) {
    pos.push_back({deg_to_rad(d), 0.2 * d});
    neg.push_back({deg_to_rad(d), 0.3 * d});
  }
  const PassiveTorqueCurve curve(0, pos, neg);
  EXPECT_NEAR(curve.held_nm(Pose(deg_to_rad(10.5), 0, 0))[0], 2.1, 1e-9);
  EXPECT_NEAR(curve.held_nm(Pose(deg_to_rad(-10.5), 0, 0))[0], -3.15, 1e-9);
  EXPECT_NEAR(curve.held_nm(Pose(deg_to_rad(30), 0, 0))[0], 4.0, 1e-9);  // flat beyond
  PatientTorqueEstimator est({15.0, 0.02}, kRateHz, curve);
  for (int k = 0; k < 10; ++k)
    est.step(Pose::Zero(), Vec3(0.5, 0, 0));
  for (int d = -15; d <= 15; ++d) {
    const Pose pose(deg_to_rad(d), 0, 0);
    const double relaxed = 0.5 + (d >= 0 ? 0.2 : 0.3) * d;
    est.step(pose, Vec3(relaxed, 0, 0));
    ASSERT_NEAR(est.raw_nm()[0], 0.0, 1e-9) << d << "°";
    est.step(pose, Vec3(relaxed - 6.0, 0, 0));
    ASSERT_NEAR(est.raw_nm()[0], 6.0, 1e-9) << d << "°";
  }
  EXPECT_THROW(PassiveTorqueCurve(3, pos, neg), std::invalid_argument);
  std::vector<PassivePoint> backwards{{0.2, 1.0}, {0.1, 2.0}};
  EXPECT_THROW(PassiveTorqueCurve(0, backwards, neg), std::invalid_argument);
}

TEST(PatientTorque, LongCurvesAreResampledWithinCapacity) {
  std::vector<PassivePoint> pos;
  for (int k = 1; k <= 1000; ++k)
    pos.push_back({k * 1e-3, 5.0 * k * 1e-3});
  const PassiveTorqueCurve curve(1, pos, {});
  EXPECT_NEAR(curve.held_nm(Pose(0, 0.5, 0))[1], 2.5, 1e-3);
  EXPECT_NEAR(curve.held_nm(Pose(0, -0.5, 0))[1], 0.0, 1e-12);  // no negative curve
}

TEST(PatientTorque, StepDoesNotAllocate) {
  std::vector<PassivePoint> pos{{0.1, 1.0}, {0.2, 3.0}};
  PatientTorqueEstimator est({15.0, 0.1}, kRateHz, PassiveTorqueCurve(0, pos, pos));
  const Kinematics kin(Geometry::paper_default());
  test::AllocationScope scope;
  double sum = 0.0;
  for (int k = 0; k < 2000; ++k) {
    // Still for the zero (two windows of 0.1 s), then moving through the curve.
    const Pose pose(k < 100 ? 0.0 : 0.2 * std::sin((k - 100) * 1e-3), 0, 0);
    Mat3 jacobian;
    (void)kin.inverse(pose, jacobian);
    sum += est.step(pose, leg_torque_nm(jacobian, Vec3(50.0, -20.0, 10.0)))[0];
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace ankle::core
