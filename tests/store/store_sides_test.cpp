// The store's clinical sides (issue 28): the affected ankle of a patient and the ankle of each
// session are kept, and a database from before sides were kept migrates with every patient
// and every therapy or assessment session "unknown" (an active session keeps the side its
// program already named). Each test opens a fresh database file.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "store_fixture.hpp"

namespace ankle::store {
namespace {

class StoreSidesTest : public StoreTest {
 protected:
  /// Runs `sql` on the closed store's file, as an older ankled's database would hold it.
  void rewrite(const char* sql) {
    store_.reset();
    exec_beside(sql);
  }
  static Patient a_patient(const std::string& pseudonym, core::Side side) {
    Patient p;
    p.pseudonym = pseudonym;
    for (const core::RomField& f : core::kRomFields)
      p.rom.*f.member = core::deg_to_rad(20.0);
    p.force_limit_n = 50.0;
    p.affected_side = side;
    return p;
  }
  static core::PlanSpec a_plan() {
    core::PlanSpec plan;
    plan.profile = core::ProfileKind::sine;
    plan.amplitude_rad = core::deg_to_rad(10.0);
    plan.omega_max_rad_s = core::deg_to_rad(20.0);
    plan.ramp_s = 1.0;
    return plan;
  }
};

TEST_F(StoreSidesTest, APatientsAffectedSideAndEachSessionsSideAreKept) {
  const Patient p = store_->add_patient(a_patient("S-1", core::Side::left));
  EXPECT_EQ(store_->patient(p.id)->affected_side, core::Side::left);
  const std::int64_t left = store_->add_session(p.id, a_plan(), core::Side::left);
  core::AssessmentSpec assessment;
  const std::int64_t right = store_->add_session(p.id, assessment, core::Side::right);
  EXPECT_EQ(store_->session(left)->side, core::Side::left);
  EXPECT_EQ(store_->session(right)->side, core::Side::right);
  EXPECT_EQ(store_->sessions(p.id).front().side, core::Side::right);  // the lists carry it too
  store_->set_session_side(left, core::Side::right);
  EXPECT_EQ(store_->session(left)->side, core::Side::right);
  Patient changed = *store_->patient(p.id);
  changed.affected_side = core::Side::right;
  (void)store_->update_patient(p.id, changed);
  EXPECT_EQ(store_->patient(p.id)->affected_side, core::Side::right);
}

TEST_F(StoreSidesTest, RecordsFromBeforeSidesMigrateAsUnknownAndActiveSessionsKeepTheirs) {
  const Patient p = store_->add_patient(a_patient("S-OLD", core::Side::left));
  const std::int64_t therapy = store_->add_session(p.id, a_plan(), core::Side::left);
  core::ActiveSpec active;
  active.side = core::Side::right;
  const std::int64_t isometric = store_->add_session(p.id, active);
  // Schema 7's database: no side column, no affected_side in the documents, nothing later.
  rewrite(
      "ALTER TABLE sessions DROP COLUMN side;"
      "UPDATE patients SET doc = json_remove(doc, '$.affected_side');"
      "DROP INDEX safety_events_by_session;"
      "DROP TABLE outbox;"
      "DROP TABLE clinic_clock;"
      "DROP TABLE clinic_history;"
      "DROP TABLE clinic_pending_raises;"
      "ALTER TABLE patients DROP COLUMN clinic_origin;"
      "ALTER TABLE patients DROP COLUMN clinic_local_id;"
      "ALTER TABLE patients DROP COLUMN clinic_state;"
      "DROP TABLE goals;"
      "DROP TABLE normal_ranges;"
      "DROP TABLE clinic;"
      "ALTER TABLE telemetry DROP COLUMN torque_nm;"
      "ALTER TABLE telemetry DROP COLUMN resistance_nm;"
      "ALTER TABLE telemetry DROP COLUMN patient_torque_nm;"
      "ALTER TABLE telemetry DROP COLUMN active_phase;"
      "ALTER TABLE telemetry DROP COLUMN push_sign;"
      "ALTER TABLE telemetry DROP COLUMN planned_rate_deg_s;"
      "ALTER TABLE active_results DROP COLUMN curve;"
      "DROP TRIGGER store_instance_kept;"
      "DROP TRIGGER store_instance_not_deleted;"
      "DROP TABLE store_instance;"
      "ALTER TABLE users DROP COLUMN disabled_at;"
      "DROP INDEX sessions_by_continued;"
      "ALTER TABLE sessions DROP COLUMN continues_session_id;"
      "DROP INDEX plan_library_names_in_use;"
      "DROP TABLE plan_library;"
      "ALTER TABLE sessions DROP COLUMN library_plan_id;"
      "ALTER TABLE sessions DROP COLUMN protocol;"
      "UPDATE schema_version SET version = 7;");
  store_ = std::make_unique<Store>(path_);
  EXPECT_EQ(store_->schema_version(), 19);
  EXPECT_EQ(store_->patient(p.id)->affected_side, core::Side::unknown);
  EXPECT_EQ(store_->session(therapy)->side, core::Side::unknown);
  EXPECT_EQ(store_->session(isometric)->side, core::Side::right);
  EXPECT_EQ(store_->session(isometric)->active->side, core::Side::right);
  EXPECT_FALSE(store_->limit_changes(p.id).empty());  // the history reads back after it
}

}  // namespace
}  // namespace ankle::store
