// The database schema as migrations: each takes the schema from version i to i + 1. Compiled
// a second time with ANKLE_STORE_PREVIOUS_SCHEMA for `ankled-previous-schema` (all but the last
// migration: the upgrade test's older package, tests/package).
#include <array>
#include <span>

#include "store_internal.hpp"

namespace ankle::store::detail {

namespace {

// Each migration takes the schema from version i to i + 1; never edit a released one.
constexpr std::array<const char*, 19> kAllMigrations = {R"sql(
CREATE TABLE users(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  role TEXT NOT NULL CHECK(role IN ('observer','therapist','admin')),
  password_hash TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE tokens(
  hash BLOB PRIMARY KEY,
  user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
  expires_at REAL NOT NULL);
CREATE TABLE patients(
  id INTEGER PRIMARY KEY,
  pseudonym TEXT NOT NULL UNIQUE,
  doc TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE plans(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  doc TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE sessions(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  plan TEXT NOT NULL,
  state TEXT NOT NULL,
  cycle INTEGER NOT NULL DEFAULT 0,
  elapsed_s REAL NOT NULL DEFAULT 0,
  created_at REAL NOT NULL,
  updated_at REAL NOT NULL);
CREATE INDEX sessions_by_patient ON sessions(patient_id, id);
CREATE TABLE repetitions(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  idx INTEGER NOT NULL,
  doc TEXT NOT NULL,
  PRIMARY KEY(session_id, idx));
CREATE TABLE safety_events(
  id INTEGER PRIMARY KEY,
  session_id INTEGER REFERENCES sessions(id),
  doc TEXT NOT NULL,
  at REAL NOT NULL);
CREATE TABLE telemetry(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  t_s REAL NOT NULL,
  planned_deg REAL, measured_deg REAL,
  d1_mm REAL, d2_mm REAL, d3_mm REAL,
  f1_n REAL, f2_n REAL, f3_n REAL,
  state TEXT);
CREATE INDEX telemetry_by_session ON telemetry(session_id, t_s);
)sql",
                                                        R"sql(
CREATE TABLE audit(
  id INTEGER PRIMARY KEY,
  at REAL NOT NULL,
  username TEXT NOT NULL,
  address TEXT NOT NULL,
  action TEXT NOT NULL,
  target TEXT NOT NULL,
  outcome TEXT NOT NULL,
  detail TEXT NOT NULL DEFAULT '');
CREATE TRIGGER audit_append_only_update BEFORE UPDATE ON audit
  BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END;
CREATE TRIGGER audit_append_only_delete BEFORE DELETE ON audit
  BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END;
ALTER TABLE sessions ADD COLUMN started_by TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN started_at REAL;
ALTER TABLE sessions ADD COLUMN ended_at REAL;
)sql",
                                                        R"sql(
ALTER TABLE sessions ADD COLUMN notes TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN pain_before INTEGER;
ALTER TABLE sessions ADD COLUMN pain_after INTEGER;
ALTER TABLE sessions ADD COLUMN end_reason TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN stopped_by TEXT NOT NULL DEFAULT '';
)sql",
                                                        R"sql(
ALTER TABLE sessions ADD COLUMN kind TEXT NOT NULL DEFAULT 'therapy'
  CHECK(kind IN ('therapy','assessment'));
CREATE TABLE assessments(
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id),
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  doc TEXT NOT NULL,
  at REAL NOT NULL);
CREATE INDEX assessments_by_patient ON assessments(patient_id, at);
)sql",
                                                        R"sql(
CREATE TABLE limit_changes(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  at REAL NOT NULL,
  username TEXT NOT NULL,
  source TEXT NOT NULL
    CHECK(source IN ('created','edited','assessment','restored','migrated')),
  session_id INTEGER REFERENCES sessions(id),
  restored_from INTEGER REFERENCES limit_changes(id),
  doc TEXT NOT NULL,
  raised TEXT NOT NULL DEFAULT '');
CREATE INDEX limit_changes_by_patient ON limit_changes(patient_id, id);
INSERT INTO limit_changes(patient_id, at, username, source, doc)
  SELECT id, created_at, '', 'migrated', doc FROM patients;
)sql",
                                                        R"sql(
CREATE TABLE idempotency_keys(
  user_id INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
  key TEXT NOT NULL,
  request TEXT NOT NULL,
  status INTEGER NOT NULL,
  body TEXT NOT NULL,
  created_at REAL NOT NULL,
  PRIMARY KEY(user_id, key));
CREATE INDEX idempotency_keys_by_age ON idempotency_keys(created_at);
)sql",
                                                        R"sql(
ALTER TABLE sessions ADD COLUMN program_kind TEXT NOT NULL DEFAULT 'therapy'
  CHECK(program_kind IN ('therapy','assessment','isometric','isokinetic'));
UPDATE sessions SET program_kind = kind;
CREATE TABLE active_results(
  session_id INTEGER NOT NULL REFERENCES sessions(id),
  idx INTEGER NOT NULL,
  doc TEXT NOT NULL,
  PRIMARY KEY(session_id, idx));
)sql",
                                                        R"sql(
-- The side of the patient's affected ankle and of each session; records from before are
-- "unknown" (an active session's spec already named its side: that one is kept).
ALTER TABLE sessions ADD COLUMN side TEXT NOT NULL DEFAULT 'unknown'
  CHECK(side IN ('left','right','unknown'));
UPDATE sessions SET side = json_extract(plan, '$.side')
  WHERE program_kind IN ('isometric','isokinetic')
    AND json_extract(plan, '$.side') IN ('left','right');
UPDATE patients SET doc = json_set(doc, '$.affected_side', 'unknown');
)sql",
                                                        R"sql(
-- The clinic's normal ranges, shipped with World J Orthop 2017;8(1):21-29 Table 5 (docs/api.md,
-- "Normal ranges"); adduction and abduction have no value there: the clinic may set one.
CREATE TABLE normal_ranges(
  direction TEXT PRIMARY KEY
    CHECK(direction IN ('plantarflexion','dorsiflexion','inversion','eversion','adduction','abduction')),
  deg REAL,
  source TEXT NOT NULL DEFAULT '',
  updated_by TEXT NOT NULL DEFAULT '',
  updated_at REAL NOT NULL DEFAULT 0);
INSERT INTO normal_ranges(direction, deg, source) VALUES
  ('plantarflexion', 50, 'World J Orthop 2017;8(1):21-29, Table 5'),
  ('dorsiflexion', 20, 'World J Orthop 2017;8(1):21-29, Table 5'),
  ('inversion', 35, 'World J Orthop 2017;8(1):21-29, Table 5'),
  ('eversion', 15, 'World J Orthop 2017;8(1):21-29, Table 5'),
  ('adduction', NULL, ''),
  ('abduction', NULL, '');
CREATE TABLE goals(
  id INTEGER PRIMARY KEY,
  patient_id INTEGER NOT NULL REFERENCES patients(id),
  direction TEXT NOT NULL
    CHECK(direction IN ('plantarflexion','dorsiflexion','inversion','eversion','adduction','abduction')),
  side TEXT NOT NULL DEFAULT 'unknown' CHECK(side IN ('left','right','unknown')),
  target_deg REAL,
  target_torque_nm REAL,
  due_date TEXT NOT NULL,
  note TEXT NOT NULL DEFAULT '',
  created_by TEXT NOT NULL,
  created_at REAL NOT NULL,
  CHECK(target_deg IS NOT NULL OR target_torque_nm IS NOT NULL));
CREATE INDEX goals_by_patient ON goals(patient_id, id);
-- The clinic's name, printed on the reports (an admin sets it).
CREATE TABLE clinic(
  id INTEGER PRIMARY KEY CHECK(id = 1),
  name TEXT NOT NULL DEFAULT '',
  updated_by TEXT NOT NULL DEFAULT '',
  updated_at REAL NOT NULL DEFAULT 0);
INSERT INTO clinic(id) VALUES(1);
-- The torques of each telemetry row (the CSV's torque columns); NULL in rows from before.
ALTER TABLE telemetry ADD COLUMN torque_nm REAL;
ALTER TABLE telemetry ADD COLUMN resistance_nm REAL;
ALTER TABLE telemetry ADD COLUMN patient_torque_nm REAL;
)sql",
                                                        R"sql(
-- An active session's recording: its phase, the direction asked and the planned speed beside
-- each sample (the CSV's planned columns; the patient's torque came with the migration before),
-- and each contraction's or stroke's curve beside its result (NULL before the curve is in).
ALTER TABLE telemetry ADD COLUMN active_phase TEXT;
ALTER TABLE telemetry ADD COLUMN push_sign INTEGER;
ALTER TABLE telemetry ADD COLUMN planned_rate_deg_s REAL;
ALTER TABLE active_results ADD COLUMN curve TEXT;
)sql",
                                                        R"sql(
-- The store's instance: a UUID (version 4) made with the database, or at the upgrade of one
-- made before, and never changed. It names this robot's record on DDS (DeviceIdentity2), so
-- that a clinic's records tell a re-imaged robot, whose session ids restart at 1, from the
-- robot it was (docs/clinic.md).
CREATE TABLE store_instance(
  id INTEGER PRIMARY KEY CHECK(id = 1),
  uuid TEXT NOT NULL CHECK(length(uuid) = 36),
  created_at REAL NOT NULL);
INSERT INTO store_instance(id, uuid, created_at)
  SELECT 1, lower(substr(h, 1, 8) || '-' || substr(h, 9, 4) || '-4' || substr(h, 14, 3) || '-' ||
                  substr('89ab', 1 + (abs(random()) % 4), 1) || substr(h, 18, 3) || '-' ||
                  substr(h, 21, 12)),
         (julianday('now') - 2440587.5) * 86400.0
  FROM (SELECT hex(randomblob(16)) AS h);
CREATE TRIGGER store_instance_kept BEFORE UPDATE ON store_instance
  BEGIN SELECT RAISE(ABORT, 'the store instance never changes'); END;
CREATE TRIGGER store_instance_not_deleted BEFORE DELETE ON store_instance
  BEGIN SELECT RAISE(ABORT, 'the store instance never changes'); END;
)sql",
                                                        R"sql(
-- An admin disables an account (PATCH /users/{name}): kept, so that the audit log and the
-- sessions it started still name it, but it can no longer log in.
ALTER TABLE users ADD COLUMN disabled_at REAL;
)sql",
                                                        R"sql(
-- The admittance modes' session kinds (issue 27): SQLite cannot change a CHECK, so the column
-- is copied aside, dropped and added again with the wider one (SQLite 3.35's DROP COLUMN).
ALTER TABLE sessions ADD COLUMN program_kind_copy TEXT;
UPDATE sessions SET program_kind_copy = program_kind;
ALTER TABLE sessions DROP COLUMN program_kind;
ALTER TABLE sessions ADD COLUMN program_kind TEXT NOT NULL DEFAULT 'therapy'
  CHECK(program_kind IN ('therapy','assessment','isometric','isokinetic','isotonic',
                         'assist_as_needed','active_rom'));
UPDATE sessions SET program_kind = program_kind_copy;
ALTER TABLE sessions DROP COLUMN program_kind_copy;
)sql",
                                                        R"sql(
-- "Continue the remaining repetitions" (issue 28): a session made of the repetitions a stopped,
-- aborted or interrupted session did not do names the session it continues (a session id; no
-- REFERENCES clause, which SQLite's DROP COLUMN refuses, so that a test can roll it back).
ALTER TABLE sessions ADD COLUMN continues_session_id INTEGER;
CREATE INDEX sessions_by_continued ON sessions(continues_session_id)
  WHERE continues_session_id IS NOT NULL;
)sql",
                                                        R"sql(
-- The clinic's plan library (issue 28): plans under a name no other plan in use has, shared
-- across patients, retired rather than deleted; a progression (JSON {step_deg, per}) widens a
-- plan across a patient's sessions. A session made from one names it (a plain id, as
-- continues_session_id) and keeps the step of the progression it ran (JSON, or NULL).
CREATE TABLE plan_library(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL CHECK(length(name) BETWEEN 1 AND 80),
  doc TEXT NOT NULL,
  progression TEXT,
  created_by TEXT NOT NULL,
  created_at REAL NOT NULL,
  updated_by TEXT NOT NULL,
  updated_at REAL NOT NULL,
  retired_at REAL);
CREATE UNIQUE INDEX plan_library_names_in_use ON plan_library(name) WHERE retired_at IS NULL;
ALTER TABLE sessions ADD COLUMN library_plan_id INTEGER;
ALTER TABLE sessions ADD COLUMN protocol TEXT;
)sql",
                                                        R"sql(
-- The clinic's outbox (docs/clinic.md): each record this robot publishes for the clinic's
-- records service, by a sequence number of its own that only grows (AUTOINCREMENT: never
-- reused, even after the newest entry is acknowledged and deleted), kept until the service
-- acknowledges it on DDS. `sample` is the record's DDS sample as JSON.
CREATE TABLE outbox(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  topic TEXT NOT NULL,
  sample TEXT NOT NULL,
  created_at REAL NOT NULL);
)sql",
                                                        R"sql(
-- Patients across the clinic's robots (docs/clinic.md, issue 29): the clinic's hybrid logical
-- clock (its state: physical ms and counter; the instance is the store's), each patient's
-- clinic id (the store instance that registered them and their id there; NULL: this store,
-- by its own id) and the clinic record last sent of them (JSON: the fields the next change is
-- compared with and the stamp of the limits, which the next change of them names as seen).
CREATE TABLE clinic_clock(
  id INTEGER PRIMARY KEY CHECK(id = 1),
  physical_ms INTEGER NOT NULL,
  counter INTEGER NOT NULL);
INSERT INTO clinic_clock(id, physical_ms, counter) VALUES(1, 0, 0);
ALTER TABLE patients ADD COLUMN clinic_origin TEXT;
ALTER TABLE patients ADD COLUMN clinic_local_id INTEGER;
ALTER TABLE patients ADD COLUMN clinic_state TEXT;
-- A raise of a patient's limits from the clinic, held until a therapist here confirms it.
CREATE TABLE clinic_pending_raises(
  patient_id INTEGER PRIMARY KEY REFERENCES patients(id),
  doc TEXT NOT NULL,
  raised TEXT NOT NULL,
  limits_hlc TEXT NOT NULL,
  received_at REAL NOT NULL);
-- Limits the clinic brought (a lowering at once, a raise once confirmed): source "clinic".
-- SQLite cannot change a CHECK: the column is copied aside, as sessions.program_kind was.
ALTER TABLE limit_changes ADD COLUMN source_copy TEXT;
UPDATE limit_changes SET source_copy = source;
ALTER TABLE limit_changes DROP COLUMN source;
ALTER TABLE limit_changes ADD COLUMN source TEXT NOT NULL DEFAULT 'edited'
  CHECK(source IN ('created','edited','assessment','restored','migrated','clinic'));
UPDATE limit_changes SET source = source_copy;
ALTER TABLE limit_changes DROP COLUMN source_copy;
)sql",
                                                        R"sql(
-- A patient's history from the clinic's other robots (docs/clinic.md, "History from every
-- robot"): their session summaries and assessments as the records service sent them
-- (ClinicPatient's `history`), read-only, replaced at each import; `doc` is the robot's DDS
-- sample's JSON (an assessment's with its curves).
CREATE TABLE clinic_history(
  patient_id INTEGER NOT NULL REFERENCES patients(id) ON DELETE CASCADE,
  kind TEXT NOT NULL CHECK(kind IN ('session','assessment')),
  store_instance TEXT NOT NULL,
  device_id TEXT NOT NULL,
  session_id INTEGER NOT NULL,
  started_at REAL,
  doc TEXT NOT NULL,
  PRIMARY KEY(patient_id, kind, store_instance, session_id));
)sql",
                                                        R"sql(
-- GET /sessions/{id} reads its safety events by session: without an index each read scanned
-- every session's events.
CREATE INDEX safety_events_by_session ON safety_events(session_id, id);
)sql"};

}  // namespace

// The upgrade test's older package runs this code on all but the last migration, so the last
// one must be one the code works without (an index): a migration a new feature needs goes
// before it. A real N-1 build from the previous release would lift that rule.
#ifdef ANKLE_STORE_PREVIOUS_SCHEMA
const std::span<const char* const> kMigrations(kAllMigrations.data(), kAllMigrations.size() - 1);
#else
const std::span<const char* const> kMigrations(kAllMigrations);
#endif

}  // namespace ankle::store::detail
