// A clinic patient's history cut to what one DDS sample carries (clinic_history.hpp,
// fit_history): the newest entries of the sessions and assessments together, by when they were
// made, as many as fit with the record; the rest counted as omitted, never a part of an entry.
#include "clinic_history.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

namespace ankle::clinic {
namespace {

using nlohmann::json;

json entry(std::int64_t session_id, double started_unix_s, std::size_t notes_bytes) {
  return {{"store_instance", "aaaaaaaa-0000-4000-8000-000000000000"},
          {"device_id", "robot-a"},
          {"session_id", session_id},
          {"sample",
           {{"started_unix_s", started_unix_s}, {"notes", std::string(notes_bytes, '\x01')}}}};
}

json record() {
  return {{"fields", {{"pseudonym", "P-1"}}}, {"clocks", json::object()}};
}

std::vector<std::int64_t> ids(const json& entries) {
  std::vector<std::int64_t> v;
  for (const json& e : entries)
    v.push_back(e.at("session_id").get<std::int64_t>());
  return v;
}

TEST(FitHistory, AHistoryThatFitsTravelsWhole) {
  const json history = {{"sessions", {entry(3, 300, 10), entry(1, 100, 10)}},
                        {"assessments", {entry(2, 200, 10)}}};
  const json got = json::parse(fit_history(record(), history, 60000));
  EXPECT_EQ(ids(got["history"]["sessions"]), (std::vector<std::int64_t>{3, 1}));
  EXPECT_EQ(ids(got["history"]["assessments"]), (std::vector<std::int64_t>{2}));
  EXPECT_EQ(got["history"]["omitted"], json({{"sessions", 0}, {"assessments", 0}}));
  EXPECT_EQ(got["fields"], record()["fields"]);
}

TEST(FitHistory, TheNewestThatFitTravelAndTheRestAreCounted) {
  // Notes of 1000 control characters: 6000 bytes each once escaped. Room for three entries.
  const json history = {
      {"sessions", {entry(5, 500, 1000), entry(3, 300, 1000), entry(1, 100, 1000)}},
      {"assessments", {entry(4, 400, 1000), entry(2, 200, 1000)}}};
  const std::size_t one = entry(5, 500, 1000).dump().size() + 1;
  const std::size_t budget =
      json::parse(fit_history(record(), json::object(), 1 << 20)).dump().size() + 3 * one + 40;
  const std::string text = fit_history(record(), history, budget);
  EXPECT_LE(text.size(), budget);
  const json got = json::parse(text);
  EXPECT_EQ(ids(got["history"]["sessions"]), (std::vector<std::int64_t>{5, 3}));
  EXPECT_EQ(ids(got["history"]["assessments"]), (std::vector<std::int64_t>{4}));
  EXPECT_EQ(got["history"]["omitted"], json({{"sessions", 1}, {"assessments", 1}}));
}

TEST(FitHistory, ARecordTooLongForAnyEntryGoesWithNone) {
  json big = record();
  big["fields"]["goals"] = std::string(500, 'g');
  const json history = {{"sessions", {entry(1, 100, 10)}}, {"assessments", json::array()}};
  const json got = json::parse(fit_history(big, history, 400));
  EXPECT_TRUE(got["history"]["sessions"].empty());
  EXPECT_EQ(got["history"]["omitted"]["sessions"], 1);
  EXPECT_EQ(got["fields"]["goals"], big["fields"]["goals"]);
}

// Seeded random histories and budgets: the text is within the budget whenever the record alone
// is; what travels is the newest entries of both lists together (every entry kept is at least as
// new as every one left out), and the newest left out would not have fitted.
TEST(FitHistory, RandomHistoriesKeepTheNewestThatFitWithinTheBudget) {
  std::mt19937 rng(20261225);
  for (int trial = 0; trial < 300; ++trial) {
    std::uniform_int_distribution<int> count(0, 30), notes(0, 4000);
    std::uniform_real_distribution<double> start(0.0, 1e6);
    json sessions = json::array(), assessments = json::array();
    std::vector<json> all;
    for (int i = 0, n = count(rng); i < n; ++i)
      all.push_back(entry(i, start(rng), notes(rng)));
    for (int i = 0, n = count(rng) / 3; i < n; ++i)
      all.push_back(entry(1000 + i, start(rng), notes(rng)));
    std::sort(all.begin(), all.end(), [](const json& a, const json& b) {
      return a["sample"]["started_unix_s"] > b["sample"]["started_unix_s"];
    });
    for (const json& e : all)
      (e["session_id"].get<std::int64_t>() < 1000 ? sessions : assessments).push_back(e);
    const std::size_t budget = std::uniform_int_distribution<std::size_t>(200, 400000)(rng);
    const std::string text =
        fit_history(record(), {{"sessions", sessions}, {"assessments", assessments}}, budget);
    const json got = json::parse(text);
    const json& h = got["history"];
    const std::size_t kept = h["sessions"].size() + h["assessments"].size();
    ASSERT_EQ(kept + h["omitted"]["sessions"].get<std::size_t>() +
                  h["omitted"]["assessments"].get<std::size_t>(),
              all.size());
    ASSERT_LE(text.size(), std::max(budget, fit_history(record(), json::object(), 0).size()));
    // The kept ones are the newest `kept` of all, each whole.
    std::vector<std::int64_t> want, have = ids(h["sessions"]);
    for (std::size_t i = 0; i < kept; ++i)
      want.push_back(all[i]["session_id"]);
    for (const std::int64_t id : ids(h["assessments"]))
      have.push_back(id);
    std::sort(want.begin(), want.end());
    std::sort(have.begin(), have.end());
    ASSERT_EQ(have, want) << "trial " << trial;
    for (const json& e : h["sessions"])
      ASSERT_NE(std::find(all.begin(), all.end(), e), all.end()) << "an entry changed on the way";
    // (The budget is counted with the omitted counts at their longest and a comma per entry: a
    // few bytes more than the text.)
    if (kept < all.size())
      ASSERT_GT(text.size() + all[kept].dump().size() + 1 + 8, budget) << "trial " << trial;
  }
}

}  // namespace
}  // namespace ankle::clinic
