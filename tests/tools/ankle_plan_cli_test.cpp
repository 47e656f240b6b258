// ankle-plan as a user runs it: JSON on stdout, exit 0 for answers, 2 for bad input.
#include <gtest/gtest.h>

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
