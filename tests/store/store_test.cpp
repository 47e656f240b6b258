// The store on its own (no daemon): schema and file modes, accounts (names, passwords, tokens
// and their expiry and revocation), the append-only audit log, the clinical record and its
// telemetry, and the start-up after a crash. Each test opens a fresh database file.
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "ankle/store/store.hpp"

namespace ankle::store {
namespace {

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("ankle-store-test-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "ankled.db").string();
    store_ = std::make_unique<Store>(path_);
  }
  void TearDown() override {
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  std::filesystem::path dir_;
  std::string path_;
  std::unique_ptr<Store> store_;
};

TEST_F(StoreTest, AFreshDatabaseIsMigratedSoundAndOwnerOnly) {
  EXPECT_EQ(store_->schema_version(), 4);
  EXPECT_TRUE(store_->integrity_ok());
  struct stat st {};
  ASSERT_EQ(::stat(path_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // Reopening keeps the version and the data.
  (void)store_->add_user("kim", Role::therapist, "long-enough-1");
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->schema_version(), 4);
  EXPECT_EQ(store_->user_count(), 1);
}

TEST_F(StoreTest, AnUnopenableDatabaseNamesThePath) {
  try {
    Store bad((dir_ / "no-such-dir" / "x.db").string());
    FAIL() << "opened a database in a directory that does not exist";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-dir"), std::string::npos) << e.what();
  }
}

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

TEST_F(StoreTest, PatientsKeepTheirDocumentAndTheirSessionsTheirRecord) {
  const nlohmann::json p = store_->add_patient({{"pseudonym", "P-1"}, {"force_limit_n", 40}});
  const std::int64_t pid = p.at("id").get<std::int64_t>();
  EXPECT_EQ(store_->patient(pid)->at("pseudonym"), "P-1");
  EXPECT_FALSE(store_->patient(pid + 100));
  nlohmann::json changed = *store_->patient(pid);
  changed["force_limit_n"] = 30;
  EXPECT_EQ(store_->update_patient(pid, changed)->at("force_limit_n"), 30);
  EXPECT_FALSE(store_->update_patient(pid + 100, changed));
  EXPECT_THROW((void)store_->add_patient({{"pseudonym", "P-1"}}), StoreError);
  const std::int64_t other =
      store_->add_patient({{"pseudonym", "P-2"}}).at("id").get<std::int64_t>();
  EXPECT_THROW((void)store_->update_patient(other, changed), StoreError);  // P-1 is taken
  EXPECT_EQ(store_->patients().size(), 2u);

  const nlohmann::json plan = {{"profile", "blended"}, {"amplitude_deg", 10}};
  const std::int64_t sid = store_->add_session(pid, plan).at("id").get<std::int64_t>();
  store_->set_session_started(sid, "kim", 1'700'000'000.0);
  store_->set_session_state(sid, "running", 1.5, 0);
  store_->add_repetition(sid, 0, {{"rom_deg", 9.9}});
  store_->set_session_notes(sid, "tolerated well", 2, std::nullopt);
  store_->set_session_state(sid, "completed", 30.0, 3, 1'700'000'030.0);
  const nlohmann::json s = *store_->session(sid);
  EXPECT_EQ(s.at("state"), "completed");
  EXPECT_EQ(s.at("started_by"), "kim");
  EXPECT_EQ(s.at("notes"), "tolerated well");
  EXPECT_EQ(s.at("pain_before"), 2);
  EXPECT_TRUE(s.at("pain_after").is_null());
  EXPECT_EQ(s.at("plan").at("amplitude_deg"), 10);
  EXPECT_EQ(store_->sessions(pid).size(), 1u);
  EXPECT_EQ(store_->sessions(pid + 100).size(), 0u);
  EXPECT_EQ(store_->sessions(std::nullopt).size(), 1u);
}

TEST_F(StoreTest, TelemetryComesBackAsWritten) {
  const std::int64_t pid = store_->add_patient({{"pseudonym", "P-1"}}).at("id").get<std::int64_t>();
  const std::int64_t sid =
      store_->add_session(pid, {{"profile", "sine"}}).at("id").get<std::int64_t>();
  std::vector<TelemetryRow> rows(3);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].t_s = 0.02 * static_cast<double>(i);
    rows[i].planned_deg = 1.0 + static_cast<double>(i);
    rows[i].measured_deg = 0.9 + static_cast<double>(i);
    rows[i].d_mm[2] = -3.5;
    rows[i].f_n[0] = 12.25;
    rows[i].state = "running";
  }
  store_->add_telemetry(sid, rows);
  store_->add_telemetry(sid, {});
  const auto back = store_->telemetry(sid);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_DOUBLE_EQ(back[2].t_s, 0.04);
  EXPECT_DOUBLE_EQ(back[2].planned_deg, 3.0);
  EXPECT_DOUBLE_EQ(back[1].measured_deg, 1.9);
  EXPECT_DOUBLE_EQ(back[0].d_mm[2], -3.5);
  EXPECT_DOUBLE_EQ(back[0].f_n[0], 12.25);
  EXPECT_EQ(back[0].state, "running");
  EXPECT_TRUE(store_->telemetry(sid + 1).empty());
}

TEST_F(StoreTest, AfterACrashLiveSessionsAreInterruptedAndEndedOnesKept) {
  const std::int64_t pid = store_->add_patient({{"pseudonym", "P-1"}}).at("id").get<std::int64_t>();
  std::vector<std::int64_t> ids;
  for (const char* state : {"created", "running", "paused", "completed", "stopped"}) {
    const std::int64_t id =
        store_->add_session(pid, {{"profile", "sine"}}).at("id").get<std::int64_t>();
    store_->set_session_state(id, state, 0.0, 0);
    ids.push_back(id);
  }
  store_ = std::make_unique<Store>(path_);   // the restart
  EXPECT_EQ(store_->mark_interrupted(), 2);  // running and paused
  EXPECT_EQ(store_->session(ids[1])->at("state"), "interrupted");
  EXPECT_EQ(store_->session(ids[2])->at("state"), "interrupted");
  EXPECT_EQ(store_->session(ids[3])->at("state"), "completed");
  EXPECT_EQ(store_->session(ids[4])->at("state"), "stopped");
  EXPECT_EQ(store_->mark_interrupted(), 0);
  EXPECT_TRUE(store_->integrity_ok());
}

TEST_F(StoreTest, SafetyEventsAreKeptPerSessionAndWithout) {
  const std::int64_t pid = store_->add_patient({{"pseudonym", "P-1"}}).at("id").get<std::int64_t>();
  const std::int64_t sid =
      store_->add_session(pid, {{"profile", "sine"}}).at("id").get<std::int64_t>();
  store_->add_safety_event(sid, {{"kind", "estop"}});
  store_->add_safety_event(std::nullopt, {{"kind", "strap_opened"}});
  const nlohmann::json mine = store_->safety_events(sid);
  ASSERT_EQ(mine.size(), 1u);
  EXPECT_EQ(mine[0].at("kind"), "estop");
  EXPECT_EQ(store_->safety_events(std::nullopt).size(), 2u);
  EXPECT_EQ(store_->safety_events(std::nullopt, 1).size(), 1u);
}

}  // namespace
}  // namespace ankle::store

namespace ankle::store {
namespace {

TEST_F(StoreTest, AnAssessmentSessionKeepsItsKindAndItsResult) {
  const auto patient = store_->add_patient({{"pseudonym", "A-1"}})["id"].get<std::int64_t>();
  const auto therapy = store_->add_session(patient, {{"cycles", 2}})["id"].get<std::int64_t>();
  const nlohmann::json spec = {{"motion", "plantarflexion_dorsiflexion"},
                               {"torque_threshold_nm", 10}};
  const nlohmann::json created = store_->add_session(patient, spec, SessionKind::assessment);
  EXPECT_EQ(created["kind"], "assessment");
  EXPECT_EQ(created["assessment"], spec);
  const auto id = created["id"].get<std::int64_t>();
  EXPECT_TRUE(store_->session(id)->at("assessment_result").is_null());
  EXPECT_TRUE(store_->assessments(patient).empty()) << "no result yet";
  const nlohmann::json result = {
      {"outcome", "completed"},
      {"directions", {{{"direction", "plantarflexion"}, {"reached_deg", 17.9}}}}};
  store_->set_assessment_result(id, result);
  const auto s = *store_->session(id);
  EXPECT_EQ(s["kind"], "assessment");
  EXPECT_EQ(s["assessment_result"], result);
  EXPECT_EQ(s["progress"]["cycles"], 0);
  EXPECT_FALSE(s.contains("plan"));
  const auto t = *store_->session(therapy);
  EXPECT_EQ(t["kind"], "therapy");
  EXPECT_EQ(t["plan"]["cycles"], 2);
  EXPECT_FALSE(t.contains("assessment_result"));
  const auto listed = store_->assessments(patient);
  ASSERT_EQ(listed.size(), 1U);
  EXPECT_EQ(listed[0]["id"], id);
  EXPECT_EQ(store_->sessions(patient).size(), 2U);
  // Reopened (the migration ran once), the result is still there.
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->session(id)->at("assessment_result"), result);
}

}  // namespace
}  // namespace ankle::store
