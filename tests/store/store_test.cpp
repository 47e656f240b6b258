// The store on its own (no daemon): schema and file modes, the clinical record and its
// telemetry, and the start-up after a crash (accounts and the audit log:
// store_accounts_test.cpp). Each test opens a fresh database file.
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/store/store.hpp"
#include "store/store_fixture.hpp"

namespace ankle::store {
namespace {

TEST_F(StoreTest, AFreshDatabaseIsMigratedSoundAndOwnerOnly) {
  EXPECT_EQ(store_->schema_version(), 19);
  EXPECT_TRUE(store_->integrity_ok());
  struct stat st {};
  ASSERT_EQ(::stat(path_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // Reopening keeps the version and the data.
  (void)store_->add_user("kim", Role::therapist, "long-enough-1");
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->schema_version(), 19);
  EXPECT_EQ(store_->user_count(), 1);
}

/// Runs `sql` on the database file itself, beside the store.
void exec_raw(const std::string& path, const char* sql, bool expect_ok = true) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK, expect_ok) << sql;
  sqlite3_close(db);
}

bool is_uuid4(const std::string& u) {
  if (u.size() != 36 || u[8] != '-' || u[13] != '-' || u[18] != '-' || u[23] != '-') return false;
  return u[14] == '4' && std::string("89ab").find(u[19]) != std::string::npos &&
         u.find_first_not_of("0123456789abcdef-") == std::string::npos;
}

TEST_F(StoreTest, ADatabaseHasOneStoreInstanceForLifeAndAnotherDatabaseAnother) {
  const std::string uuid = store_->instance_uuid();
  EXPECT_TRUE(is_uuid4(uuid)) << uuid;
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->instance_uuid(), uuid);
  const Store other((dir_ / "other.db").string());
  EXPECT_NE(const_cast<Store&>(other).instance_uuid(), uuid);
  // The schema itself keeps it.
  exec_raw(path_, "UPDATE store_instance SET uuid = 'x'", false);
  exec_raw(path_, "DELETE FROM store_instance", false);
  EXPECT_EQ(store_->instance_uuid(), uuid);
}

TEST_F(StoreTest, ADatabaseMadeBeforeTheStoreInstanceGetsOneAtUpgrade) {
  store_.reset();
  // The database as schema 10 left it: no store instance (and none of the later migrations).
  exec_raw(path_,
           "DROP TRIGGER store_instance_kept; DROP TRIGGER store_instance_not_deleted; "
           "DROP TABLE store_instance; DROP INDEX safety_events_by_session; DROP TABLE outbox; "
           "DROP TABLE clinic_clock; DROP TABLE clinic_pending_raises; DROP TABLE clinic_history; "
           "ALTER TABLE patients DROP COLUMN clinic_origin; "
           "ALTER TABLE patients DROP COLUMN clinic_local_id; "
           "ALTER TABLE patients DROP COLUMN clinic_state; "
           "ALTER TABLE users DROP COLUMN disabled_at; DROP INDEX sessions_by_continued; "
           "ALTER TABLE sessions DROP COLUMN continues_session_id; "
           "DROP INDEX plan_library_names_in_use; DROP TABLE plan_library; "
           "ALTER TABLE sessions DROP COLUMN library_plan_id; ALTER TABLE sessions DROP COLUMN "
           "protocol; "
           "UPDATE schema_version SET version = 10");
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->schema_version(), 19);
  EXPECT_TRUE(is_uuid4(store_->instance_uuid())) << store_->instance_uuid();
}

TEST_F(StoreTest, AnUnopenableDatabaseNamesThePath) {
  try {
    Store bad((dir_ / "no-such-dir" / "x.db").string());
    FAIL() << "opened a database in a directory that does not exist";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-dir"), std::string::npos) << e.what();
  }
}

/// A patient as the API would have checked it: the given pseudonym, limits of 30° and 40 N.
Patient a_patient(const std::string& pseudonym, double force_limit_n = 40.0) {
  Patient p;
  p.pseudonym = pseudonym;
  for (const core::RomField& f : core::kRomFields)
    p.rom.*f.member = core::deg_to_rad(30.0);
  p.force_limit_n = force_limit_n;
  return p;
}

core::PlanSpec a_plan(int cycles = 3) {
  core::PlanSpec plan;
  plan.profile = core::ProfileKind::sine;
  plan.amplitude_rad = core::deg_to_rad(10.0);
  plan.omega_max_rad_s = core::deg_to_rad(20.0);
  plan.ramp_s = 1.0;
  plan.cycles = cycles;
  return plan;
}

// The stored state of a loop state has its name, which is what the database has always held.
TEST(SessionStates, TheLoopsStatesKeepTheirNamesAndEveryNameReadsBack) {
  for (int i = 0; i <= static_cast<int>(control::SessionState::aborted); ++i) {
    const auto loop = static_cast<control::SessionState>(i);
    EXPECT_EQ(to_string(session_state(loop)), control::to_string(loop));
  }
  for (const std::string_view name : kSessionStateNames)
    EXPECT_EQ(to_string(*session_state_from_string(name)), name);
  EXPECT_FALSE(session_state_from_string("runnning"));
  EXPECT_EQ(session_kind_from_string("assessment"), SessionKind::assessment);
  EXPECT_FALSE(session_kind_from_string("Therapy"));
}

TEST_F(StoreTest, EveryLimitChangeIsKeptWithItsOriginNewestFirst) {
  const Patient p = store_->add_patient(a_patient("P-H"), {"kim", "created", {}, {}, {}});
  Patient raised = p;
  raised.rom.plantarflexion_rad = p.rom.plantarflexion_rad + core::deg_to_rad(2.0);
  ASSERT_TRUE(store_->update_patient(p.id, raised,
                                     LimitOrigin{"kim", "edited", {}, {}, {"plantarflexion"}}));
  Patient renamed = raised;
  renamed.display_name = "no limit changed";
  ASSERT_TRUE(store_->update_patient(p.id, renamed));  // no origin: no entry
  const std::vector<LimitChange> history = store_->limit_changes(p.id);
  ASSERT_EQ(history.size(), 2u);
  EXPECT_EQ(history[0].origin.source, "edited");
  EXPECT_EQ(history[0].origin.raised, std::vector<std::string>{"plantarflexion"});
  EXPECT_NEAR(history[0].rom.plantarflexion_rad, raised.rom.plantarflexion_rad, 1e-9);
  EXPECT_EQ(history[1].origin.source, "created");
  EXPECT_EQ(history[1].origin.username, "kim");
  EXPECT_NEAR(history[1].rom.plantarflexion_rad, p.rom.plantarflexion_rad, 1e-9);
  EXPECT_EQ(store_->limit_change(history[1].id)->patient_id, p.id);
  EXPECT_FALSE(store_->limit_change(history[0].id + 100));
  EXPECT_TRUE(store_->limit_changes(p.id + 100).empty());
}

TEST_F(StoreTest, PatientsKeepTheirRecordAndTheirSessionsTheirClinicalOne) {
  const Patient p = store_->add_patient(a_patient("P-1"));
  const std::int64_t pid = p.id;
  EXPECT_GT(pid, 0);
  EXPECT_EQ(store_->patient(pid)->pseudonym, "P-1");
  EXPECT_NEAR(store_->patient(pid)->rom.inversion_rad, core::deg_to_rad(30.0), 1e-12);
  EXPECT_FALSE(store_->patient(pid + 100));
  Patient changed = *store_->patient(pid);
  changed.force_limit_n = 30.0;
  changed.rom.dorsiflexion_rad = core::deg_to_rad(12.5);
  const auto updated = store_->update_patient(pid, changed);
  ASSERT_TRUE(updated);
  EXPECT_EQ(updated->id, pid);
  EXPECT_DOUBLE_EQ(store_->patient(pid)->force_limit_n, 30.0);
  EXPECT_NEAR(store_->patient(pid)->rom.dorsiflexion_rad, core::deg_to_rad(12.5), 1e-12);
  EXPECT_FALSE(store_->update_patient(pid + 100, changed));
  EXPECT_THROW((void)store_->add_patient(a_patient("P-1")), StoreError);
  const std::int64_t other = store_->add_patient(a_patient("P-2")).id;
  EXPECT_THROW((void)store_->update_patient(other, changed), StoreError);  // P-1 is taken
  EXPECT_EQ(store_->patients().size(), 2u);

  const std::int64_t sid = store_->add_session(pid, a_plan());
  EXPECT_EQ(store_->session(sid)->state, SessionState::created);
  store_->set_session_started(sid, "kim", 1'700'000'000.0);
  store_->set_session_state(sid, control::SessionState::running, 1.5, 0);
  EXPECT_FALSE(store_->session(sid)->ended_at);
  session::RepetitionReport report;
  report.index = 0;
  report.rom_positive_deg = 9.9;
  report.sparc = {-1.5, std::numeric_limits<double>::quiet_NaN()};
  store_->add_repetition(sid, {report, 1'700'000'010.0});
  store_->set_session_notes(sid, {"tolerated well", 2, std::nullopt});
  store_->set_session_state(sid, control::SessionState::completed, 30.0, 3, 1'700'000'030.0);
  const Session s = *store_->session(sid);
  EXPECT_EQ(s.kind, SessionKind::therapy);
  EXPECT_EQ(s.state, SessionState::completed);
  EXPECT_EQ(s.started_by, "kim");
  EXPECT_EQ(s.started_at, 1'700'000'000.0);
  EXPECT_EQ(s.ended_at, 1'700'000'030.0);
  EXPECT_EQ(s.cycle, 3);
  EXPECT_EQ(s.cycles(), 3);
  EXPECT_EQ(s.notes.notes, "tolerated well");
  EXPECT_EQ(s.notes.pain_before, 2);
  EXPECT_FALSE(s.notes.pain_after);
  ASSERT_TRUE(s.plan);
  EXPECT_NEAR(s.plan->amplitude_rad, core::deg_to_rad(10.0), 1e-12);
  EXPECT_EQ(s.plan->profile, core::ProfileKind::sine);
  EXPECT_FALSE(s.assessment);
  ASSERT_EQ(s.repetitions.size(), 1u);
  EXPECT_DOUBLE_EQ(s.repetitions[0].report.rom_positive_deg, 9.9);
  EXPECT_EQ(s.repetitions[0].ended_unix_s, 1'700'000'010.0);
  ASSERT_EQ(s.repetitions[0].report.sparc.size(), 2u);
  EXPECT_DOUBLE_EQ(s.repetitions[0].report.sparc[0], -1.5);
  EXPECT_TRUE(std::isnan(s.repetitions[0].report.sparc[1]));  // stored as null
  EXPECT_EQ(store_->sessions(pid).size(), 1u);
  EXPECT_TRUE(store_->sessions(pid).front().repetitions.empty()) << "lists carry no repetitions";
  EXPECT_EQ(store_->sessions(pid + 100).size(), 0u);
  EXPECT_EQ(store_->sessions(std::nullopt).size(), 1u);

  const PlanRecord saved = store_->add_plan(pid, a_plan(5));
  const auto plans = store_->plans(pid);
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_EQ(plans[0].id, saved.id);
  EXPECT_EQ(plans[0].plan.cycles, 5);
  EXPECT_DOUBLE_EQ(plans[0].created_at, saved.created_at);
}

TEST_F(StoreTest, TelemetryComesBackAsWritten) {
  const std::int64_t pid = store_->add_patient(a_patient("P-1")).id;
  const std::int64_t sid = store_->add_session(pid, a_plan());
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
  const std::int64_t pid = store_->add_patient(a_patient("P-1")).id;
  std::vector<std::int64_t> ids;
  for (const auto state :
       {control::SessionState::ready, control::SessionState::running, control::SessionState::paused,
        control::SessionState::completed, control::SessionState::stopped}) {
    const std::int64_t id = store_->add_session(pid, a_plan());
    store_->set_session_state(id, state, 0.0, 0);
    ids.push_back(id);
  }
  const std::int64_t never_started = store_->add_session(pid, a_plan());
  store_ = std::make_unique<Store>(path_);   // the restart
  EXPECT_EQ(store_->mark_interrupted(), 3);  // ready, running and paused
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(store_->session(ids[i])->state, SessionState::interrupted);
    EXPECT_TRUE(store_->session(ids[i])->ended_at);
  }
  EXPECT_EQ(store_->session(ids[3])->state, SessionState::completed);
  EXPECT_EQ(store_->session(ids[4])->state, SessionState::stopped);
  EXPECT_EQ(store_->session(never_started)->state, SessionState::created);
  EXPECT_EQ(store_->mark_interrupted(), 0);
  EXPECT_TRUE(store_->integrity_ok());
}

/// A safety event as the loop's supervisor reports it: a force over its limit on leg 2.
SafetyEventRecord an_event(std::optional<std::int64_t> session_id) {
  SafetyEventRecord e;
  e.t_s = 12.5;
  e.kind = "force";
  e.value = 310.0;
  e.limit = 300.0;
  e.unit = "N";
  e.action = "quick_stop";
  e.leg = 2;
  e.session_id = session_id;
  return e;
}

TEST_F(StoreTest, SafetyEventsAreKeptPerSessionAndWithout) {
  const std::int64_t pid = store_->add_patient(a_patient("P-1")).id;
  const std::int64_t sid = store_->add_session(pid, a_plan());
  store_->add_safety_event(an_event(sid));
  SafetyEventRecord bus = an_event(std::nullopt);
  bus.kind = "pdo_length";
  bus.value = std::numeric_limits<double>::infinity();  // not a finite number: stored as null
  bus.leg.reset();
  bus.cob_id = 0x282;
  store_->add_safety_event(bus);
  const auto mine = store_->safety_events(sid);
  ASSERT_EQ(mine.size(), 1u);
  EXPECT_EQ(mine[0].kind, "force");
  EXPECT_EQ(mine[0].leg, 2);
  EXPECT_EQ(mine[0].session_id, sid);
  EXPECT_DOUBLE_EQ(mine[0].value, 310.0);
  EXPECT_EQ(store_->session(sid)->events.size(), 1u);
  const auto all = store_->safety_events(std::nullopt);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].kind, "pdo_length");  // newest first
  EXPECT_EQ(all[0].cob_id, 0x282);
  EXPECT_FALSE(all[0].leg);
  EXPECT_FALSE(all[0].session_id);
  EXPECT_TRUE(std::isnan(all[0].value));
  EXPECT_EQ(store_->safety_events(std::nullopt, 1).size(), 1u);
}

}  // namespace
}  // namespace ankle::store

namespace ankle::store {
namespace {

TEST_F(StoreTest, AnActiveSessionKeepsItsKindItsProgramAndEachResult) {
  const std::int64_t patient = store_->add_patient(a_patient("A-2")).id;
  core::ActiveSpec spec;
  spec.kind = core::ActiveKind::isokinetic;
  spec.side = core::Side::right;
  spec.isokinetic.speed_rad_s = core::deg_to_rad(20.0);
  spec.isokinetic.negative_stroke = core::Contraction::eccentric;
  const std::int64_t id = store_->add_session(patient, spec);
  core::ActiveResult r;
  r.kind = core::ActiveKind::isokinetic;
  r.sign = -1;
  r.contraction = core::Contraction::eccentric;
  r.peak_nm = 21.234;
  r.work_j = 7.5;
  r.mean_speed_rad_s = core::deg_to_rad(19.9);
  store_->add_active_result(id, r);
  r.index = 1;
  store_->add_active_result(id, r);
  const Session s = *store_->session(id);
  EXPECT_EQ(s.kind, SessionKind::isokinetic);
  ASSERT_TRUE(s.active);
  EXPECT_EQ(s.active->side, core::Side::right);
  EXPECT_EQ(s.active->isokinetic.negative_stroke, core::Contraction::eccentric);
  EXPECT_NEAR(s.active->isokinetic.speed_rad_s, core::deg_to_rad(20.0), 1e-12);
  EXPECT_FALSE(s.plan);
  ASSERT_EQ(s.active_results.size(), 2U);
  EXPECT_EQ(s.active_results[1].index, 1);
  EXPECT_EQ(s.active_results[0].contraction, core::Contraction::eccentric);
  EXPECT_DOUBLE_EQ(s.active_results[0].peak_nm, 21.23);  // recorded to 0.01
  EXPECT_EQ(store_->sessions(patient).front().kind, SessionKind::isokinetic);
  // No curve until it is set; then the second result's, beside it (rounded to 0.01).
  ASSERT_EQ(s.active_curves.size(), 2U);
  EXPECT_TRUE(s.active_curves[1].empty());
  store_->set_active_curve(id, 1, {{0.0, -10.0, 1.5}, {0.125, -9.75, 2.456}});
  const Session with = *store_->session(id);
  EXPECT_TRUE(with.active_curves[0].empty());
  ASSERT_EQ(with.active_curves[1].size(), 2U);
  EXPECT_DOUBLE_EQ(with.active_curves[1][1].t_s, 0.13);
  EXPECT_DOUBLE_EQ(with.active_curves[1][1].angle_deg, -9.75);
  EXPECT_DOUBLE_EQ(with.active_curves[1][1].torque_nm, 2.46);
  // The recording keeps an active sample's phase, direction asked, planned speed and torque.
  TelemetryRow passive, active;
  active.t_s = 1.0;
  active.active = true;
  active.phase = "stroke";
  active.push_sign = -1;
  active.planned_rate_deg_s = 20.0;
  active.patient_torque_nm = -12.5;
  store_->add_telemetry(id, {passive, active});
  const auto rows = store_->telemetry(id);
  ASSERT_EQ(rows.size(), 2U);
  EXPECT_FALSE(rows[0].active);
  EXPECT_TRUE(rows[1].active);
  EXPECT_EQ(rows[1].phase, "stroke");
  EXPECT_EQ(rows[1].push_sign, -1);
  EXPECT_DOUBLE_EQ(rows[1].planned_rate_deg_s, 20.0);
  EXPECT_DOUBLE_EQ(rows[1].patient_torque_nm, -12.5);
}

TEST_F(StoreTest, AnAssessmentSessionKeepsItsKindAndItsResult) {
  const std::int64_t patient = store_->add_patient(a_patient("A-1")).id;
  const std::int64_t therapy = store_->add_session(patient, a_plan(2));
  core::AssessmentSpec spec;
  spec.torque_threshold_nm = 10.0;
  spec.max_positive_rad = core::deg_to_rad(25.0);
  const std::int64_t id = store_->add_session(patient, spec);
  const Session created = *store_->session(id);
  EXPECT_EQ(created.kind, SessionKind::assessment);
  ASSERT_TRUE(created.assessment);
  EXPECT_DOUBLE_EQ(created.assessment->torque_threshold_nm, 10.0);
  EXPECT_NEAR(*created.assessment->max_positive_rad, core::deg_to_rad(25.0), 1e-12);
  EXPECT_FALSE(created.assessment->max_negative_rad);
  EXPECT_FALSE(created.plan);
  EXPECT_FALSE(created.assessment_result);
  EXPECT_EQ(created.cycles(), 0);
  EXPECT_TRUE(store_->assessments(patient).empty()) << "no result yet";
  AssessmentResult result;
  result.torque_threshold_nm = 10.0;
  result.speed_deg_s = 2.0;
  result.outcome = SessionState::stopped;
  result.directions = {{1, 17.9, 9.87, core::AssessmentStop::torque_threshold},
                       {-1, 20.0, 3.5, core::AssessmentStop::range_end}};
  result.curves[0] = {{0.1, 0.2}, {17.9, 9.87}};
  store_->set_assessment_result(id, result);
  const auto check = [&](const Session& s) {
    EXPECT_EQ(s.kind, SessionKind::assessment);
    ASSERT_TRUE(s.assessment_result);
    const AssessmentResult& r = *s.assessment_result;
    EXPECT_EQ(r.outcome, SessionState::stopped);
    EXPECT_DOUBLE_EQ(r.speed_deg_s, 2.0);
    ASSERT_EQ(r.directions.size(), 2u);
    EXPECT_EQ(r.directions[0].sign, 1);
    EXPECT_DOUBLE_EQ(r.directions[0].reached_deg, 17.9);
    EXPECT_EQ(r.directions[0].stop, core::AssessmentStop::torque_threshold);
    EXPECT_EQ(r.directions[1].stop, core::AssessmentStop::range_end);
    ASSERT_EQ(r.curves[0].size(), 2u);
    EXPECT_DOUBLE_EQ(r.curves[0][1].resistance_nm, 9.87);
    EXPECT_TRUE(r.curves[1].empty());
  };
  check(*store_->session(id));
  const Session t = *store_->session(therapy);
  EXPECT_EQ(t.kind, SessionKind::therapy);
  EXPECT_EQ(t.cycles(), 2);
  EXPECT_FALSE(t.assessment_result);
  const auto listed = store_->assessments(patient);
  ASSERT_EQ(listed.size(), 1U);
  EXPECT_EQ(listed[0].id, id);
  EXPECT_EQ(store_->sessions(patient).size(), 2U);
  // Reopened (the migration ran once), the result is still there.
  store_ = std::make_unique<Store>(path_);
  check(*store_->session(id));
}

// A database the JSON-era store wrote (documents as the API's JSON, as they are on devices):
// the typed store reads every record of it.
TEST_F(StoreTest, DocumentsWrittenBeforeTheTypedRecordsReadBack) {
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  const char* rows = R"sql(
INSERT INTO patients(id, pseudonym, doc, created_at) VALUES(1, 'P-9',
  '{"display_name":"","force_limit_n":40,"pseudonym":"P-9","rom_limits_deg":{"abduction":15,
  "adduction":15,"dorsiflexion":12.5,"eversion":15,"inversion":15,"plantarflexion":30}}', 1.0);
INSERT INTO sessions(id, patient_id, plan, kind, state, created_at, updated_at, started_by,
  started_at, ended_at, pain_before) VALUES(7, 1,
  '{"amplitude_deg":10,"amplitude_neg_deg":10,"cycles":2,"hold_s":0,"motion":
  "plantarflexion_dorsiflexion","omega_max_deg_s":20,"profile":"sine","ramp_s":1,
  "warmup_cycles":0,"warmup_start_fraction":0.5}', 'therapy', 'aborted', 2.0, 3.0, 'kim', 2.5,
  3.0, 4);
INSERT INTO repetitions(session_id, idx, doc) VALUES(7, 0, '{"constant_speed_fraction":0.8,
  "fluctuations":1,"index":0,"ldlj":[-7.5],"max_tracking_error_mm":0.4,"paused":false,
  "peak_force_n":55,"rom_negative_deg":9.8,"rom_positive_deg":9.9,"sparc":[null],
  "t_end_s":6.3,"t_start_s":1.2,"warmup":false}');
INSERT INTO safety_events(session_id, doc, at) VALUES(7, '{"action":"quick_stop","kind":"estop",
  "leg":null,"limit":0,"session_id":7,"t_s":7.5,"unit":"","value":1}', 3.0);
)sql";
  ASSERT_EQ(sqlite3_exec(db, rows, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  store_ = std::make_unique<Store>(path_);
  const auto p = store_->patient(1);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->pseudonym, "P-9");
  EXPECT_NEAR(p->rom.dorsiflexion_rad, core::deg_to_rad(12.5), 1e-12);
  const auto s = store_->session(7);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, SessionState::aborted);
  EXPECT_EQ(s->plan->cycles, 2);
  EXPECT_EQ(s->notes.pain_before, 4);
  ASSERT_EQ(s->repetitions.size(), 1u);
  EXPECT_FALSE(s->repetitions[0].ended_unix_s);  // reports before 0.1.0 had none
  EXPECT_TRUE(std::isnan(s->repetitions[0].report.sparc.at(0)));
  ASSERT_EQ(s->events.size(), 1u);
  EXPECT_EQ(s->events[0].kind, "estop");
  EXPECT_FALSE(s->events[0].leg);
}

TEST_F(StoreTest, AnUnreadableDocumentIsAStoreErrorNamingIt) {
  const std::int64_t pid = store_->add_patient(a_patient("P-1")).id;
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(db, "UPDATE patients SET doc = '{\"pseudonym\": 3}'", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(db);
  store_ = std::make_unique<Store>(path_);
  try {
    (void)store_->patient(pid);
    ADD_FAILURE() << "read a damaged document";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("patient " + std::to_string(pid)), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace ankle::store
