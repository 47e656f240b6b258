// Metrics (docs/planning.md): SPARC and LDLJ reference values, turning points and fluctuations,
// the measured-motion pipeline (zero-phase filter, central differences).
#include "ankle/core/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ankle/core/units.hpp"

namespace ankle::core {
namespace {

TEST(Smoothness, SpecReferenceValues) {
  std::vector<double> gaussian, minjerk;
  for (int k = 0; k < 200; ++k) {
    const double t = -1.0 + 0.01 * k;
    gaussian.push_back(std::exp(-5 * t * t));
  }
  for (int k = 0; k < 100; ++k) {
    const double tau = 0.01 * k;
    minjerk.push_back(30 * tau * tau - 60 * tau * tau * tau + 30 * tau * tau * tau * tau);
  }
  EXPECT_NEAR(sparc(gaussian, 100.0), -1.41403, 1e-4);
  EXPECT_NEAR(ldlj(gaussian, 100.0), -5.81636, 1e-4);
  EXPECT_NEAR(ldlj(minjerk, 100.0), -5.22414, 1e-4);
}

TEST(Smoothness, ANoisierProfileScoresWorse) {
  std::vector<double> smooth, rough;
  for (int k = 0; k < 400; ++k) {
    const double t = -2.0 + 0.01 * k;
    smooth.push_back(std::exp(-5 * t * t / 4));
    rough.push_back(smooth.back() * (1.0 + 0.3 * std::sin(2 * kPi * 2 * t)));
  }
  EXPECT_LT(sparc(rough, 100.0), sparc(smooth, 100.0));
  EXPECT_LT(ldlj(rough, 100.0), ldlj(smooth, 100.0));
}

TEST(TurningPoints, HysteresisIgnoresSmallWiggles) {
  const std::vector<double> x = {0, 1, 2, 1.9, 2.5, 1.0, 0.95, 1.02, -1, 0};
  EXPECT_EQ(count_turning_points(x, 0.2), 2);   // the peak 2.5 and the trough −1
  EXPECT_EQ(count_turning_points(x, 0.01), 6);  // also 2, 1.9 and 0.95 turn by more than δ
  EXPECT_EQ(count_turning_points(std::vector<double>{1, 1, 1}, 0.1), 0);
}

TEST(Fluctuations, IdealPlanScoresZero) {
  const Kinematics kin(Geometry::paper_default());
  for (const char* name : {"paper"}) {
    PlanSpec s = *preset(name);
    s.cycles = 3;
    for (const ProfileKind kind : {ProfileKind::trapezoid, ProfileKind::blended,
                                   ProfileKind::scurve, ProfileKind::minjerk}) {
      s.profile = kind;
      const Plan plan(s);
      EXPECT_EQ(compute_metrics(sample_plan(plan, 500.0), plan, kin).fluctuations, 0)
          << to_string(kind);
    }
  }
}

// A measured angle that rings like a compliant servo: after each acceleration step of the
// trapezoid a 3 Hz, ζ = 0.15 response, as the simulator's servo model produces.
std::vector<double> ringing_angle(const Plan& plan, double rate_hz, double gain, int& expected) {
  const MotionSeries ideal = sample_plan(plan, rate_hz);
  std::vector<double> angle = ideal.angle;
  const double wn = 2 * kPi * 3.0, zeta = 0.15, wd = wn * std::sqrt(1 - zeta * zeta);
  std::vector<double> step_times;
  for (std::size_t k = 1; k < ideal.size(); ++k) {
    if (std::abs(ideal.accel[k] - ideal.accel[k - 1]) > 1e-9) step_times.push_back(ideal.time(k));
  }
  expected = static_cast<int>(step_times.size());
  for (std::size_t k = 0; k < angle.size(); ++k) {
    const double t = ideal.time(k);
    for (const double ts : step_times) {
      if (t < ts) continue;
      const double tau = t - ts;
      angle[k] += gain * std::exp(-zeta * wn * tau) * std::sin(wd * tau);
    }
  }
  return angle;
}

TEST(Fluctuations, RingingOnAMeasuredSignalIsCounted) {
  const Kinematics kin(Geometry::paper_default());
  PlanSpec s = *preset("paper");
  s.profile = ProfileKind::trapezoid;
  const Plan plan(s);
  int steps = 0;
  const double rate = 500.0;
  // Ringing of ±0.0012 rad/s on the speed at 3 Hz: a few swings above δ = 0.0018 rad/s.
  const auto angle = ringing_angle(plan, rate, 2e-4, steps);
  // Corners at 2, 5, 9, 12, 14 (a double step between the excursions), 16, 19, 23, 26 s.
  ASSERT_EQ(steps, 9);
  const MotionSeries measured = from_measured_angle(angle, 0.0, rate);
  const Metrics m = compute_metrics(measured, plan, kin);
  EXPECT_GE(m.fluctuations, steps);  // every step rings at least one swing past δ
  EXPECT_LE(m.fluctuations, 8 * steps);
  // Without the ringing, the same pipeline finds none.
  const MotionSeries clean = from_measured_angle(sample_plan(plan, rate).angle, 0.0, rate);
  EXPECT_EQ(compute_metrics(clean, plan, kin).fluctuations, 0);
  // More ringing, more fluctuations.
  const auto strong = ringing_angle(plan, rate, 1e-3, steps);
  EXPECT_GT(compute_metrics(from_measured_angle(strong, 0.0, rate), plan, kin).fluctuations,
            m.fluctuations);
}

TEST(MeasuredPipeline, ButterworthIsZeroPhaseAndCutsHighFrequencies) {
  const double rate = 500.0;
  std::vector<double> slow, fast;
  for (int k = 0; k < 5000; ++k) {
    const double t = k / rate;
    slow.push_back(std::sin(2 * kPi * 0.5 * t));
    fast.push_back(std::sin(2 * kPi * 60.0 * t));
  }
  const auto fs = butterworth_filtfilt(slow, rate, 10.0);
  const auto ff = butterworth_filtfilt(fast, rate, 10.0);
  double err = 0.0, rest = 0.0;
  for (std::size_t k = 100; k + 100 < fs.size(); ++k) {
    err = std::max(err, std::abs(fs[k] - slow[k]));  // no lag, no attenuation at 0.5 Hz
    rest = std::max(rest, std::abs(ff[k]));
  }
  EXPECT_LT(err, 1e-4);
  EXPECT_LT(rest, 0.001);  // (10/60)^4 ≈ 8e-4: two passes of 2nd order
}

TEST(MeasuredPipeline, MetricsOfAMeasuredIdealMotionMatchThePlan) {
  const Kinematics kin(Geometry::paper_default());
  const Plan plan(*preset("paper"));
  const MotionSeries ideal = sample_plan(plan, 500.0);
  const MotionSeries measured = from_measured_angle(ideal.angle, 0.0, 500.0);
  const Metrics a = compute_metrics(ideal, plan, kin);
  const Metrics b = compute_metrics(measured, plan, kin);
  EXPECT_EQ(b.fluctuations, 0);
  EXPECT_NEAR(b.constant_speed_fraction, a.constant_speed_fraction, 0.01);
  EXPECT_NEAR(b.peak_accel_rad_s2, a.peak_accel_rad_s2, 0.02 * a.peak_accel_rad_s2);
  ASSERT_EQ(b.sparc.size(), 2u);
  EXPECT_NEAR(b.sparc[0], a.sparc[0], 0.05);
  EXPECT_NEAR(b.ankle_misalignment_m, a.ankle_misalignment_m, 1e-5);
}

TEST(Misalignment, IsTheLargestAnkleCentreDisplacement) {
  const Kinematics kin(Geometry::paper_default());
  const Plan plan(*preset("paper"));
  const Metrics m = compute_metrics(sample_plan(plan, 100.0), plan, kin);
  // The ankle centre sits 87.5 mm from the S joint; rotating it by α moves it 2·r·sin(α/2).
  const double r = std::hypot(0.045, 0.075);
  EXPECT_NEAR(m.ankle_misalignment_m, 2 * r * std::sin(0.45 / 2), 1e-9);
}

}  // namespace
}  // namespace ankle::core
