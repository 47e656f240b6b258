// The clinic's outbox in the store (docs/clinic.md): sequence numbers that only grow, across
// acknowledgements and a reopened database, entries kept until they are acknowledged, and a
// record of the robot's own written with its outbox row in one transaction (both or neither).
#include <gtest/gtest.h>

#include <string>

#include "ankle/store/store.hpp"
#include "store/store_fixture.hpp"

namespace ankle::store {
namespace {

TEST_F(StoreTest, OutboxSequenceNumbersOnlyGrowAndSurviveAcknowledgementAndReopening) {
  const std::int64_t a = store_->outbox_append("ankle_rehab_SessionSummary", R"({"x":1})");
  const std::int64_t b = store_->outbox_append("ankle_rehab_SafetyEvent", R"({"x":2})");
  EXPECT_GT(b, a);
  EXPECT_EQ(store_->outbox_size(), 2);
  // The newest acknowledged and forgotten: its number is still never given again.
  EXPECT_EQ(store_->outbox_acknowledge({b}), 1);
  store_ = std::make_unique<Store>(path_);
  const std::int64_t c = store_->outbox_append("ankle_rehab_SessionState", R"({"x":3})");
  EXPECT_GT(c, b);
  const auto pending = store_->outbox_pending(0, 10);
  ASSERT_EQ(pending.size(), 2u);
  EXPECT_EQ(pending[0].seq, a);
  EXPECT_EQ(pending[0].topic, "ankle_rehab_SessionSummary");
  EXPECT_EQ(pending[0].sample, R"({"x":1})");
  EXPECT_EQ(pending[1].seq, c);
}

TEST_F(StoreTest, OutboxPendingPagesInOrderAndAcknowledgementsAreIdempotent) {
  for (int i = 0; i < 5; ++i)
    (void)store_->outbox_append("ankle_rehab_RepetitionReport", std::to_string(i));
  const auto first = store_->outbox_pending(0, 2);
  ASSERT_EQ(first.size(), 2u);
  const auto rest = store_->outbox_pending(first.back().seq, 10);
  ASSERT_EQ(rest.size(), 3u);
  EXPECT_EQ(rest.front().sample, "2");
  EXPECT_EQ(store_->outbox_acknowledge({first[0].seq, first[1].seq}), 2);
  // Acknowledged again (a resend's second acknowledgement): nothing more to forget.
  EXPECT_EQ(store_->outbox_acknowledge({first[0].seq, 9999}), 0);
  EXPECT_EQ(store_->outbox_size(), 3);
  EXPECT_EQ(store_->outbox_pending(0, 10).front().sample, "2");
}

/// A safety event outside any session: a record of the robot's own that needs no session row.
SafetyEventRecord estop_event() {
  SafetyEventRecord e;
  e.kind = "estop";
  e.action = "estop";
  e.t_s = 1.0;
  return e;
}

TEST_F(StoreTest, ARecordAndItsOutboxRowAreWrittenTogether) {
  const std::int64_t before = store_->outbox_append("ankle_rehab_SessionState", "{}");
  const std::int64_t seq =
      store_->write_with_outbox({"ankle_rehab_SafetyEvent", R"({"kind":"estop"})"},
                                [&] { store_->add_safety_event(estop_event()); });
  EXPECT_GT(seq, before);
  EXPECT_EQ(store_->outbox_newest(), seq);
  ASSERT_EQ(store_->safety_events(std::nullopt).size(), 1u);
  const auto pending = store_->outbox_pending(before, 10);
  ASSERT_EQ(pending.size(), 1u);
  EXPECT_EQ(pending[0].seq, seq);
  EXPECT_EQ(pending[0].topic, "ankle_rehab_SafetyEvent");
  EXPECT_EQ(pending[0].sample, R"({"kind":"estop"})");
  // Reopened (a restart): both were committed.
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->safety_events(std::nullopt).size(), 1u);
  EXPECT_EQ(store_->outbox_size(), 2);
}

TEST_F(StoreTest, ARecordRefusedByAConstraintLeavesNoOutboxRow) {
  Repetition r;
  r.report.index = 0;
  // Session 42 does not exist: the repetition's foreign key refuses it, after the safety event
  // of the same record was written.
  EXPECT_THROW((void)store_->write_with_outbox({"ankle_rehab_RepetitionReport", "{}"},
                                               [&] {
                                                 store_->add_safety_event(estop_event());
                                                 store_->add_repetition(42, r);
                                               }),
               StoreError);
  EXPECT_EQ(store_->outbox_size(), 0);
  EXPECT_TRUE(store_->safety_events(std::nullopt).empty());
  EXPECT_EQ(store_->outbox_newest(), 0);
}

TEST_F(StoreTest, AnOutboxRowTheDatabaseRefusesTakesItsRecordBackToo) {
  // The outbox's insert fails as a full disk would fail it, after the record was written.
  exec_beside(
      "CREATE TRIGGER outbox_full BEFORE INSERT ON outbox "
      "BEGIN SELECT RAISE(ABORT, 'database or disk is full'); END");
  EXPECT_THROW((void)store_->write_with_outbox({"ankle_rehab_SafetyEvent", "{}"},
                                               [&] { store_->add_safety_event(estop_event()); }),
               StoreError);
  EXPECT_TRUE(store_->safety_events(std::nullopt).empty());
  EXPECT_EQ(store_->outbox_size(), 0);
  // The store goes on: once the disk has room, the next record and its row are kept.
  exec_beside("DROP TRIGGER outbox_full");
  (void)store_->write_with_outbox({"ankle_rehab_SafetyEvent", "{}"},
                                  [&] { store_->add_safety_event(estop_event()); });
  EXPECT_EQ(store_->safety_events(std::nullopt).size(), 1u);
  EXPECT_EQ(store_->outbox_size(), 1);
}

}  // namespace
}  // namespace ankle::store
