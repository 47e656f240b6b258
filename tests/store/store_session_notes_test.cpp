// A session's side, notes and pain leave the robot (docs/clinic.md, "A session's side, notes
// and pain"): a `session_notes` outbox record at the session's creation and at each change, in
// the change's transaction, each with the session's details as they are now.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <vector>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "store_fixture.hpp"

namespace ankle::store {
namespace {

using nlohmann::json;

std::vector<json> session_notes(Store& store) {
  std::vector<json> out;
  for (const OutboxEntry& e : store.outbox_pending(0, 100))
    if (e.topic == "session_notes") out.push_back(json::parse(e.sample));
  return out;
}

TEST_F(StoreTest, EachSessionsSideNotesAndPainLeaveInTheOutboxAtCreationAndEachChange) {
  Patient patient;
  patient.pseudonym = "P-NOTES";
  for (const core::RomField& f : core::kRomFields)
    patient.rom.*f.member = core::deg_to_rad(20.0);
  patient.force_limit_n = 50.0;
  const Patient p = store_->add_patient(patient);
  core::AssessmentSpec assessment;
  const std::int64_t id = store_->add_session(p.id, assessment, core::Side::left);
  std::vector<json> sent = session_notes(*store_);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0], (json{{"session_id", id},
                           {"patient_pseudonym", "P-NOTES"},
                           {"side", "left"},
                           {"notes", ""},
                           {"pain_before", nullptr},
                           {"pain_after", nullptr}}));

  const std::string hostile = "\"quoted\"\n'; DROP TABLE sessions;--\tü 痛み 🦶";
  store_->set_session_notes(id, {hostile, 4, 0});
  store_->set_session_side(id, core::Side::right);
  sent = session_notes(*store_);
  ASSERT_EQ(sent.size(), 3u);
  EXPECT_EQ(sent[1]["notes"], hostile);
  EXPECT_EQ(sent[1]["pain_before"], 4);
  EXPECT_EQ(sent[1]["pain_after"], 0);
  EXPECT_EQ(sent[1]["side"], "left");
  EXPECT_EQ(sent[2]["side"], "right");
  EXPECT_EQ(sent[2]["notes"], hostile);
  // In order: the newest last, by a sequence number that only grows.
  const auto pending = store_->outbox_pending(0, 100);
  EXPECT_LT(pending.front().seq, pending.back().seq);
}

}  // namespace
}  // namespace ankle::store
