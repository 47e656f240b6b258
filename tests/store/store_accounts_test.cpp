// The store's accounts (names, passwords, tokens and their expiry and revocation) and the
// append-only audit log with its per-address aggregation. Each test opens a fresh database file.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "ankle/store/store.hpp"
#include "store/store_fixture.hpp"

namespace ankle::store {
namespace {

TEST_F(StoreTest, UserNamesThatCouldForgeALogLineAreRefused) {
  EXPECT_TRUE(valid_user_name("kim.lee@ward-3_a"));
  EXPECT_FALSE(valid_user_name(""));
  EXPECT_FALSE(valid_user_name(std::string(65, 'a')));
  EXPECT_FALSE(valid_user_name("kim\nankled: emergency stop"));
  EXPECT_FALSE(valid_user_name(std::string("kim\0x", 5)));
  EXPECT_FALSE(valid_user_name("kim lee"));
  EXPECT_THROW((void)store_->add_user("kim\n", Role::therapist, "long-enough-1"), StoreError);
}

TEST_F(StoreTest, PasswordsAreCheckedAndNeverStoredPlain) {
  const User u = store_->add_user("kim", Role::therapist, "correct-horse-1");
  EXPECT_THROW((void)store_->add_user("kim", Role::admin, "another-pass-2"), StoreError);
  EXPECT_THROW((void)store_->add_user("lee", Role::admin, "short"), StoreError);
  const auto ok = store_->check_password("kim", "correct-horse-1");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->id, u.id);
  EXPECT_EQ(ok->role, Role::therapist);
  EXPECT_FALSE(store_->check_password("kim", "correct-horse-2"));
  EXPECT_FALSE(store_->check_password("nobody", "correct-horse-1"));
  // The file holds a hash, not the password.
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT password_hash FROM users", -1, &q, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(q), SQLITE_ROW);
  const std::string hash(reinterpret_cast<const char*>(sqlite3_column_text(q, 0)));
  sqlite3_finalize(q);
  sqlite3_close(db);
  EXPECT_EQ(hash.find("correct-horse-1"), std::string::npos);
  EXPECT_EQ(hash.rfind("$argon2id$", 0), 0u) << hash;
}

// The I/O threads' lookup (a body's deadline, the e-stop's log line) never waits, and a database
// write of another thread does not make a known token unknown to it: the token cache has a lock
// of its own. Before, a telemetry or outbox write in progress turned a therapist's slow body into
// a stranger's, closed after the short deadline (api.estop_lane, on CI).
TEST_F(StoreTest, ACachedTokenIsKnownWhileAnotherThreadWritesTheDatabase) {
  const User u = store_->add_user("kim", Role::therapist, "correct-horse-1");
  const IssuedToken t = store_->issue_token(u, 3600.0);
  ASSERT_TRUE(store_->user_for_token(t.token));  // in the cache now
  std::optional<User> seen;
  (void)store_->write_with_outbox({"ankle_rehab_Test", "{}"}, [&] {
    // The store is held here, in a transaction: another thread looks the token up.
    std::thread io([&] { seen = store_->cached_user_for_token(t.token); });
    io.join();
  });
  ASSERT_TRUE(seen);
  EXPECT_EQ(seen->name, "kim");
}

TEST_F(StoreTest, TokensNameTheirUserUntilRevokedOrExpired) {
  const User u = store_->add_user("kim", Role::admin, "correct-horse-1");
  const IssuedToken t = store_->issue_token(u, 3600.0);
  EXPECT_GE(t.token.size(), 32u);
  const auto who = store_->user_for_token(t.token);
  ASSERT_TRUE(who);
  EXPECT_EQ(who->name, "kim");
  EXPECT_EQ(who->role, Role::admin);
  ASSERT_TRUE(store_->cached_user_for_token(t.token));  // looked up once: in memory now
  EXPECT_FALSE(store_->user_for_token(t.token + "x"));
  EXPECT_FALSE(store_->user_for_token(""));
  store_->revoke_token(t.token);
  EXPECT_FALSE(store_->user_for_token(t.token));
  EXPECT_FALSE(store_->cached_user_for_token(t.token));
  const IssuedToken expired = store_->issue_token(u, -1.0);
  EXPECT_FALSE(store_->user_for_token(expired.token));
  EXPECT_FALSE(store_->token_expires_at(expired.token));
  const IssuedToken live = store_->issue_token(u, 3600.0);
  ASSERT_TRUE(store_->token_expires_at(live.token));
  EXPECT_DOUBLE_EQ(*store_->token_expires_at(live.token), live.expires_at);
  store_->revoke_token(live.token);
  EXPECT_FALSE(store_->token_expires_at(live.token));
  // Tokens live in the database: another Store on the same file knows them.
  const IssuedToken kept = store_->issue_token(u, 3600.0);
  store_ = std::make_unique<Store>(path_);
  EXPECT_TRUE(store_->user_for_token(kept.token));
}

TEST_F(StoreTest, TheAuditLogIsNewestFirstPagedAndAppendOnly) {
  for (int i = 0; i < 5; ++i) {
    AuditEntry e;
    e.username = "kim";
    e.address = "127.0.0.1";
    e.action = "session.start";
    e.target = "session/" + std::to_string(i);
    e.outcome = i == 3 ? "wrong_state" : "ok";
    store_->add_audit(e);
  }
  const auto newest = store_->audit(2);
  ASSERT_EQ(newest.size(), 2u);
  EXPECT_EQ(newest[0].target, "session/4");
  EXPECT_EQ(newest[1].target, "session/3");
  EXPECT_EQ(newest[1].outcome, "wrong_state");
  EXPECT_GT(newest[0].at, 0.0);
  const auto older = store_->audit(10, newest[1].id);
  ASSERT_EQ(older.size(), 3u);
  EXPECT_EQ(older[0].target, "session/2");
  // The schema itself refuses to change history.
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  EXPECT_NE(sqlite3_exec(db, "UPDATE audit SET outcome = 'ok'", nullptr, nullptr, nullptr),
            SQLITE_OK);
  EXPECT_NE(sqlite3_exec(db, "DELETE FROM audit", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
}

/// An unverified request's entry (no valid token), as write_audit makes it, at `at_unix_s`.
AuditEntry stranger(const std::string& address, double at_unix_s) {
  AuditEntry e;
  e.at = at_unix_s;
  e.address = address;
  e.action = "POST /api/v1/" + std::string(160, 'a');
  e.outcome = "401 unauthorized";
  return e;
}

/// Rows written in full and the requests the aggregate rows count.
struct AuditTally {
  std::size_t rows = 0, full = 0;
  std::int64_t counted = 0;
};
AuditTally tally(Store& store) {
  AuditTally t;
  for (const AuditEntry& e : store.audit(10000)) {
    ++t.rows;
    if (e.action == "aggregate") {
      t.counted += nlohmann::json::parse(e.detail).at("count").get<std::int64_t>();
    } else {
      ++t.full;
    }
  }
  return t;
}

// The probe's finding: 3 000 token-less POSTs added 3 000 rows to a table that is never pruned.
TEST_F(StoreTest, AnAddressWithoutALoginAddsAtMostARowAMinuteAndLosesNoCount) {
  const double t0 = 1.7e9;  // the entries' own clock
  for (int i = 0; i < 3600 * 4; ++i)
    store_->add_unverified_audit(stranger("10.0.0.9", t0 + i * 0.25));
  store_.reset();  // the last minute's count is written on closing
  store_ = std::make_unique<Store>(path_);
  const AuditTally t = tally(*store_);
  EXPECT_LE(t.rows, 61u);  // an hour
  EXPECT_EQ(t.full, 1u);   // the first, as it was; then one aggregate row a minute
  EXPECT_EQ(static_cast<std::int64_t>(t.full) + t.counted, 3600 * 4);
  const auto rows = store_->audit(1);
  const auto detail = nlohmann::json::parse(rows.at(0).detail);
  EXPECT_EQ(detail.at("outcomes").at("401 unauthorized"), detail.at("count"));
  EXPECT_EQ(rows.at(0).address, "10.0.0.9");
}

TEST_F(StoreTest, AQuietAddressHasEachRequestInFullAndVerifiedOnesAreNeverAggregated) {
  const double t0 = 1.7e9;
  for (int i = 0; i < 5; ++i)
    store_->add_unverified_audit(stranger("10.0.0.9", t0 + i * 90.0));
  for (int i = 0; i < 100; ++i) {
    AuditEntry e = stranger("10.0.0.8", t0 + 500.0 + i * 0.01);
    e.username = "kim";
    store_->add_audit(e);
  }
  const AuditTally t = tally(*store_);
  EXPECT_EQ(t.rows, 105u);
  EXPECT_EQ(t.full, 105u);
}

TEST_F(StoreTest, AggregateRowsNameTheUsersTriedAndStayBoundedOverManyAddresses) {
  const double t0 = 1.7e9;
  // Ten failed logins in a minute: the first in full, nine counted with the names tried.
  for (int i = 0; i < 10; ++i) {
    AuditEntry e = stranger("10.0.0.7", t0 + i);
    e.username = i % 2 == 0 ? "therapist" : "name-" + std::to_string(i);
    store_->add_unverified_audit(e);
  }
  // 3 000 addresses at once (a spoofing network): followed up to a bound, the rest together.
  for (int i = 0; i < 3000; ++i)
    store_->add_unverified_audit(stranger("10.1." + std::to_string(i), t0 + 10.0));
  store_.reset();
  store_ = std::make_unique<Store>(path_);
  const AuditTally t = tally(*store_);
  EXPECT_EQ(static_cast<std::int64_t>(t.full) + t.counted, 3010);
  EXPECT_LE(t.rows, 1024u + 2u + 1u);
  bool found = false;
  for (const AuditEntry& e : store_->audit(10000)) {
    if (e.address != "10.0.0.7" || e.action != "aggregate") continue;
    const auto users = nlohmann::json::parse(e.detail).at("usernames");
    EXPECT_EQ(users.at("therapist"), 4);  // 2, 4, 6, 8 (0 was the row in full)
    EXPECT_LE(users.size(), 9u);          // at most 8 names and "…"
    found = true;
  }
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace ankle::store
