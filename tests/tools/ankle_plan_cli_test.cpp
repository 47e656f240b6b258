// ankle-plan as a user runs it: JSON on stdout, exit 0 for answers, 2 for bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/process.hpp"

namespace {

using nlohmann::json;

ankle::test::ProcessResult plan(const std::vector<std::string>& args) {
  return ankle::test::run_process(ANKLE_PLAN_BIN, args);
}

json plan_json(const std::vector<std::string>& args) {
  const auto r = plan(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return json::parse(r.out);
}

void expect_usage_error(const std::vector<std::string>& args, const std::string& fragment) {
  const auto r = plan(args);
  EXPECT_EQ(r.exit_code, 2) << "args: " << args.back();
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
  // One line.
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

TEST(AnklePlanIk, ReferencePose) {
  const json doc = plan_json({"ik", "--pose-deg", "25.783,0,0"});
  EXPECT_NEAR(doc["displacement_mm"][0].get<double>(), -57.669495, 1e-5);
  EXPECT_NEAR(doc["displacement_mm"][1].get<double>(), 55.608465, 1e-5);
  EXPECT_NEAR(doc["lengths_mm"][1].get<double>(), 453.363415, 1e-5);
  EXPECT_EQ(doc["pose_deg"].size(), 3u);
  EXPECT_EQ(doc["ankle_center_mm"].size(), 3u);
  EXPECT_TRUE(doc["reachable"].get<bool>());
  EXPECT_TRUE(doc["violations"].empty());
}

TEST(AnklePlanIk, NegativeValuesInEqualsForm) {
  const json doc = plan_json({"ik", "--pose-deg=-25.783,0,0"});
  EXPECT_NEAR(doc["displacement_mm"][0].get<double>(), 50.307416, 1e-5);
}

TEST(AnklePlanIk, UnreachablePoseIsAnAnswer) {
  const json doc = plan_json({"ik", "--pose-deg=-30,0,0"});
  EXPECT_FALSE(doc["reachable"].get<bool>());
  ASSERT_EQ(doc["violations"].size(), 1u);
  EXPECT_EQ(doc["violations"][0]["limit"], "dorsiflexion");
  EXPECT_NEAR(doc["violations"][0]["value"].get<double>(), 30.0, 1e-9);
  EXPECT_NEAR(doc["violations"][0]["max"].get<double>(), 28.0, 1e-9);
  const json stroke = plan_json({"ik", "--pose-deg", "28,20,30"});
  EXPECT_EQ(stroke["violations"][0]["limit"], "stroke_leg1");
  EXPECT_NEAR(stroke["violations"][0]["max"].get<double>(), 100.0, 1e-9);
}

TEST(AnklePlanFk, RoundTripsTheReferenceRow) {
  const json doc = plan_json({"fk", "--displacement-mm=-16.673614,25.729799,21.971774"});
  EXPECT_NEAR(doc["pose_deg"][0].get<double>(), 10.0, 1e-5);
  EXPECT_NEAR(doc["pose_deg"][1].get<double>(), 5.0, 1e-5);
  EXPECT_NEAR(doc["pose_deg"][2].get<double>(), -8.0, 1e-5);
  EXPECT_LE(doc["residual_mm"].get<double>(), 1e-9);
  EXPECT_GT(doc["iterations"].get<int>(), 0);
}

TEST(AnklePlanFk, UnreachableInputExitsTwo) {
  expect_usage_error({"fk", "--displacement-mm", "100,100,-100"}, "no pose");
  expect_usage_error({"fk", "--displacement-mm", "150,0,0"}, "out_of_stroke");
}

TEST(AnklePlan, BadArgumentsExitTwoWithOneLine) {
  expect_usage_error({"ik", "--pose-deg", "nan,0,0"}, "not finite");
  expect_usage_error({"ik", "--pose-deg", "inf,0,0"}, "not finite");
  expect_usage_error({"ik", "--pose-deg", "a,0,0"}, "not a number");
  expect_usage_error({"ik", "--pose-deg", "1,2"}, "three comma-separated");
  expect_usage_error({"ik", "--pose-deg", "1,2,3,4"}, "three comma-separated");
  expect_usage_error({"ik", "--pose-deg", "1,,3"}, "not a number");
  expect_usage_error({"ik"}, "--pose-deg");
  expect_usage_error({"ik", "--pose-deg"}, "--pose-deg");
  expect_usage_error({"fk", "--displacement-mm", "1e999,0,0"}, "--displacement-mm");
  expect_usage_error({"nonsense"}, "nonsense");
  expect_usage_error({"ik", "--pose-deg", "0,0,0", "--geometry", "/nonexistent.toml"},
                     "cannot open file");
}

TEST(AnklePlan, GeometryFileChangesTheAnswer) {
  const std::string path = testing::TempDir() + "/geometry_test.toml";
  {
    std::ofstream out(path);
    out << "[limits.rom_deg]\nplantarflexion = 10\n";
  }
  const json doc = plan_json({"ik", "--pose-deg", "12,0,0", "--geometry", path});
  EXPECT_FALSE(doc["reachable"].get<bool>());
  EXPECT_EQ(doc["violations"][0]["limit"], "plantarflexion");
  {
    std::ofstream out(path);
    out << "[geometry]\nbase_radius_mm = \"x\"\n";
  }
  expect_usage_error({"ik", "--pose-deg", "0,0,0", "--geometry", path}, "geometry.base_radius_mm");
  std::remove(path.c_str());
}

}  // namespace

namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    out.push_back(text.substr(start, end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

TEST(AnklePlanTrajectory, CsvHeaderAndRows) {
  const auto r = plan({"trajectory", "--preset", "paper", "--format", "csv", "--rate-hz", "10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(r.out);
  ASSERT_EQ(lines[0], "t_s,angle_deg,omega_deg_s,accel_deg_s2,jerk_deg_s3,d1_mm,d2_mm,d3_mm");
  EXPECT_EQ(lines.size(), 1u + 281u);  // 28 s at 10 Hz, both ends
  // t = 7 s is the plantarflexion peak: 25.783°, d = the reference of docs/kinematics.md.
  const std::string& peak = lines[1 + 70];
  EXPECT_EQ(peak.rfind("7.000000,25.783", 0), 0u) << peak;
  EXPECT_NE(peak.find("-57.669"), std::string::npos) << peak;
}

TEST(AnklePlanTrajectory, JsonColumnsAndWarnings) {
  const json doc = plan_json({"trajectory", "--preset", "table1-x", "--rate-hz", "5"});
  EXPECT_EQ(doc["plan"]["profile"], "sine");
  EXPECT_EQ(doc["samples"]["t_s"].size(), doc["samples"]["angle_deg"].size());
  EXPECT_EQ(doc["samples"]["displacement_mm"].size(), 3u);
  ASSERT_FALSE(doc["violations"].empty());
  EXPECT_EQ(doc["violations"][0]["limit"], "plantarflexion");
  EXPECT_GT(doc["violations"][0]["t_s"].get<double>(), 0.0);
  ASSERT_EQ(doc["warnings"].size(), 1u);
}

TEST(AnklePlanTrajectory, ExplicitPlanOptions) {
  const json doc =
      plan_json({"trajectory", "--profile", "scurve", "--motion", "inversion_eversion",
                 "--amplitude-deg", "15", "--amplitude-neg-deg", "10", "--omega-max-deg-s", "5",
                 "--ramp-s", "1", "--cycles", "2", "--hold-s", "1", "--rate-hz", "50"});
  const auto& angle = doc["samples"]["angle_deg"];
  double lo = 0, hi = 0;
  for (const auto& a : angle) {
    lo = std::min(lo, a.get<double>());
    hi = std::max(hi, a.get<double>());
  }
  EXPECT_NEAR(hi, 15.0, 1e-6);
  EXPECT_NEAR(lo, -10.0, 1e-6);
  EXPECT_EQ(doc["plan"]["motion"], "inversion_eversion");
  EXPECT_NEAR(doc["duration_s"].get<double>(), 2 * (2 * (3 + 1) + 2 * (2 + 1) + 2 * 1.0), 1e-9);
}

TEST(AnklePlanMetrics, PaperPresetBlendedVersusTrapezoid) {
  const json blended = plan_json({"metrics", "--preset", "paper"});
  const json trapezoid = plan_json({"metrics", "--preset", "paper", "--profile", "trapezoid"});
  for (const char* key :
       {"duration_s", "constant_speed_fraction", "peak_accel_deg_s2", "peak_jerk_deg_s3",
        "fluctuations", "sparc", "ldlj", "ankle_misalignment_mm", "violations"}) {
    EXPECT_TRUE(blended.contains(key)) << key;
  }
  EXPECT_NEAR(blended["constant_speed_fraction"].get<double>(), 0.5106, 2e-4);
  EXPECT_NEAR(trapezoid["constant_speed_fraction"].get<double>(), 0.4571, 2e-4);
  EXPECT_EQ(blended["fluctuations"], 0);
  EXPECT_EQ(blended["sparc"].size(), 2u);
  EXPECT_NEAR(blended["peak_accel_deg_s2"].get<double>(), 4.05, 1e-6);
  EXPECT_GT(trapezoid["peak_jerk_deg_s3"].get<double>(),
            100 * blended["peak_jerk_deg_s3"].get<double>());
  // A wider band counts more samples.
  const json wide = plan_json({"metrics", "--preset", "paper", "--band", "0.2"});
  EXPECT_GT(wide["constant_speed_fraction"].get<double>(), 0.55);
}

TEST(AnklePlanMetrics, MeasuredSamplesFromACsv) {
  const std::string path = testing::TempDir() + "/measured.csv";
  const auto r = plan({"trajectory", "--preset", "paper", "--format", "csv", "--rate-hz", "200"});
  ASSERT_EQ(r.exit_code, 0);
  {
    std::ofstream out(path);
    out << r.out;
  }
  const json m = plan_json({"metrics", "--preset", "paper", "--samples", path});
  EXPECT_EQ(m["source"], "samples");
  EXPECT_EQ(m["fluctuations"], 0);
  EXPECT_NEAR(m["constant_speed_fraction"].get<double>(), 0.51, 0.02);
  EXPECT_TRUE(m["violations"].empty());
  {
    std::ofstream out(path);
    out << "t_s,angle_deg\n0,1\n0.1,2\n0.2,x\n";
  }
  expect_usage_error({"metrics", "--preset", "paper", "--samples", path}, ":4: angle_deg");
  {
    std::ofstream out(path);
    out << "time,angle\n0,1\n";
  }
  expect_usage_error({"metrics", "--preset", "paper", "--samples", path},
                     "needs columns t_s and angle_deg");
  std::remove(path.c_str());
  expect_usage_error({"metrics", "--preset", "paper", "--samples", "/nonexistent.csv"},
                     "cannot open");
}

TEST(AnklePlanFit, PaperStyleAndContinuous) {
  const json c1 = plan_json({"fit", "--preset", "paper"});
  ASSERT_EQ(c1["actuators"].size(), 3u);
  const auto& seg = c1["actuators"][0]["segments"];
  ASSERT_EQ(seg.size(), 6u);
  EXPECT_EQ(seg[0]["coeffs"].size(), 3u);
  EXPECT_DOUBLE_EQ(seg[0]["t0"].get<double>(), 0.0);
  EXPECT_NEAR(seg[5]["t1"].get<double>(), 14.0, 1e-12);
  EXPECT_LT(c1["max_jump_mm"].get<double>(), 1e-9);
  EXPECT_LT(c1["max_error_mm"].get<double>(), 1.0);
  EXPECT_GT(c1["rms_error_mm"].get<double>(), 0.0);
  const json none = plan_json(
      {"fit", "--preset", "paper", "--continuity", "none", "--segments", "6", "--degree", "2"});
  EXPECT_GT(none["max_jump_mm"].get<double>(), 1e-6);
  EXPECT_EQ(none["continuity"], "none");
  expect_usage_error({"fit", "--preset", "paper", "--continuity", "c2"}, "--continuity");
  expect_usage_error({"fit", "--preset", "paper", "--degree", "0"}, "--degree");
  expect_usage_error({"fit", "--preset", "paper", "--span", "year"}, "--span");
}

TEST(AnklePlanPlans, BadPlanOptionsExitTwo) {
  expect_usage_error({"metrics"}, "--profile is required without --preset");
  expect_usage_error({"metrics", "--preset", "nope"}, "unknown preset");
  expect_usage_error({"metrics", "--preset", "paper", "--profile", "square"}, "unknown profile");
  expect_usage_error({"metrics", "--preset", "paper", "--motion", "twist"}, "unknown motion");
  expect_usage_error({"metrics", "--preset", "paper", "--ramp-s", "9"},
                     "--ramp-s: ramp longer than a quarter excursion");
  expect_usage_error({"metrics", "--preset", "paper", "--amplitude-deg", "nan"}, "not finite");
  expect_usage_error({"metrics", "--preset", "paper", "--amplitude-deg", "-5"}, "--amplitude-deg");
  expect_usage_error({"metrics", "--preset", "paper", "--cycles", "0"}, "--cycles");
  expect_usage_error({"metrics", "--preset", "paper", "--cycles", "x"}, "--cycles");
  expect_usage_error({"metrics", "--preset", "paper", "--band", "0"}, "--band");
  // The planner's field is warmup_start_fraction; the user typed --warmup-start.
  expect_usage_error({"metrics", "--preset", "paper", "--warmup-start", "2"},
                     "--warmup-start: must be in (0, 1]");
  expect_usage_error({"trajectory", "--preset", "paper", "--format", "xml"}, "--format");
  expect_usage_error({"trajectory", "--preset", "paper", "--rate-hz", "0"}, "--rate-hz");
  expect_usage_error({"trajectory", "--profile", "blended", "--motion", "inversion_eversion",
                      "--amplitude-deg", "10", "--omega-max-deg-s", "5"},
                     "--ramp-s is required");
}

}  // namespace
