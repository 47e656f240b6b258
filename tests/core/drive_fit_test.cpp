// Drive functions (docs/planning.md): continuity, error bounds, the paper's independent stages.
#include "ankle/core/drive_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace ankle::core {
namespace {

class DriveFitTest : public ::testing::Test {
 protected:
  Kinematics kin_{Geometry::paper_default()};
  Plan plan_{*preset("paper")};
};

double horner_global(const std::vector<double>& c, double t) {
  double v = 0.0;
  for (auto it = c.rbegin(); it != c.rend(); ++it)
    v = v * t + *it;
  return v;
}

TEST_F(DriveFitTest, C1FitIsContinuousInValueAndSlope) {
  const DriveFit fit = fit_drive_functions(plan_, kin_, {});
  EXPECT_DOUBLE_EQ(fit.t_end_s, 14.0);
  for (const ActuatorFit& a : fit.actuators) {
    ASSERT_EQ(a.segments.size(), 6u);
    EXPECT_LT(a.max_jump_m, 1e-12);
    for (std::size_t s = 0; s + 1 < a.segments.size(); ++s) {
      const double t = a.segments[s].t1_s, h = 1e-6;
      const double slope_left = (a.segments[s].evaluate(t) - a.segments[s].evaluate(t - h)) / h;
      const double slope_right =
          (a.segments[s + 1].evaluate(t + h) - a.segments[s + 1].evaluate(t)) / h;
      EXPECT_NEAR(slope_left, slope_right, 1e-6);
    }
  }
}

TEST_F(DriveFitTest, ErrorBoundsAgainstTheExactIk) {
  const DriveFit fit = fit_drive_functions(plan_, kin_, {});
  for (int leg = 0; leg < 2; ++leg) {
    // Legs 1 and 2 move ~±57 mm; six quadratics follow within a millimetre.
    EXPECT_LT(fit.actuators[leg].max_error_m, 1.0e-3) << leg;
    EXPECT_GT(fit.actuators[leg].max_error_m, 0.0);
    EXPECT_LE(fit.actuators[leg].rms_error_m, fit.actuators[leg].max_error_m);
  }
  EXPECT_LT(fit.actuators[2].max_error_m, 1e-9);  // leg 3 does not move in this motion
  // More segments or a higher degree fit better.
  FitOptions finer;
  finer.segments = 12;
  FitOptions cubic;
  cubic.degree = 3;
  const double base = fit.actuators[0].max_error_m;
  EXPECT_LT(fit_drive_functions(plan_, kin_, finer).actuators[0].max_error_m, base);
  EXPECT_LT(fit_drive_functions(plan_, kin_, cubic).actuators[0].max_error_m, base);
}

TEST_F(DriveFitTest, IndependentStagesReportTheirJumps) {
  FitOptions paper_style;
  paper_style.continuity = Continuity::none;
  const DriveFit loose = fit_drive_functions(plan_, kin_, paper_style);
  const DriveFit c1 = fit_drive_functions(plan_, kin_, {});
  ASSERT_EQ(loose.actuators[0].jumps_m.size(), 5u);
  EXPECT_GT(loose.actuators[0].max_jump_m, 1e-6);
  // Unconstrained least squares can only fit the samples better.
  EXPECT_LE(loose.actuators[0].rms_error_m, c1.actuators[0].rms_error_m * 1.05);
}

TEST_F(DriveFitTest, GlobalCoefficientsEvaluateLikeTheLocalForm) {
  const DriveFit fit = fit_drive_functions(plan_, kin_, {});
  for (const ActuatorFit& a : fit.actuators) {
    for (const PolySegment& s : a.segments) {
      for (double t = s.t0_s; t <= s.t1_s; t += 0.25) {
        EXPECT_NEAR(horner_global(s.coeffs, t), s.evaluate(t), 1e-12);
      }
    }
  }
}

TEST_F(DriveFitTest, WholePlanAndBadOptions) {
  PlanSpec s = *preset("paper");
  s.cycles = 2;
  const Plan two(s);
  FitOptions all;
  all.t_end_s = two.duration_s();
  all.segments = 24;
  const DriveFit fit = fit_drive_functions(two, kin_, all);
  EXPECT_LT(fit.actuators[0].max_error_m, 1.0e-3);
  FitOptions bad;
  bad.degree = 0;
  EXPECT_THROW((void)fit_drive_functions(plan_, kin_, bad), std::invalid_argument);
  bad = {};
  bad.segments = 0;
  EXPECT_THROW((void)fit_drive_functions(plan_, kin_, bad), std::invalid_argument);
  bad = {};
  bad.degree = 1;
  EXPECT_THROW((void)fit_drive_functions(plan_, kin_, bad), std::invalid_argument);
  bad = {};
  bad.segments = 200;
  bad.degree = 7;  // 14 s / 200 at 100 Hz: 7 samples for 8 coefficients
  EXPECT_THROW((void)fit_drive_functions(plan_, kin_, bad), std::invalid_argument);
  bad = {};
  bad.t_end_s = 100.0;
  EXPECT_THROW((void)fit_drive_functions(plan_, kin_, bad), std::invalid_argument);
}

}  // namespace
}  // namespace ankle::core
