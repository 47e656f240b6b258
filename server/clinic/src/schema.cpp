// The clinic records schema's migrations (schema.hpp). Each takes the schema from version i to
// i + 1; a released one is never edited. Every row of a robot's record names the robot by
// devices.id, which stands for (store_instance, device_id): a re-imaged robot, whose store is
// new and whose session ids restart at 1, is another device row and overwrites nothing. Each
// row keeps the sample it was made from (`sample`, JSONB), so that a resend is compared with
// what was first written (first write wins; a differing resend is a row of `conflicts`).
#include "ankle/clinic/schema.hpp"

#include <array>
#include <pqxx/transaction>

namespace ankle::clinic {
namespace {

constexpr std::array<const char*, 7> kMigrations = {R"sql(
-- The samples' JSON to SQL values: a wall-clock time (0: none), arrays in their order.
CREATE FUNCTION unix_time(seconds double precision) RETURNS timestamptz
  LANGUAGE sql IMMUTABLE AS $$ SELECT to_timestamp(nullif(seconds, 0)) $$;
CREATE FUNCTION json_float8s(j jsonb) RETURNS double precision[]
  LANGUAGE sql IMMUTABLE AS $$
    SELECT coalesce(array_agg(e::double precision ORDER BY i), '{}')
    FROM jsonb_array_elements_text(j) WITH ORDINALITY AS a(e, i) $$;
CREATE FUNCTION json_texts(j jsonb) RETURNS text[]
  LANGUAGE sql IMMUTABLE AS $$
    SELECT coalesce(array_agg(e ORDER BY i), '{}')
    FROM jsonb_array_elements_text(j) WITH ORDINALITY AS a(e, i) $$;

CREATE TABLE devices(
  id bigserial PRIMARY KEY,
  -- the robot's store instance (made with its database, DeviceIdentity2.store_instance)
  store_instance uuid NOT NULL,
  device_id text NOT NULL,
  model text NOT NULL,
  software_version text NOT NULL,
  mode text NOT NULL,
  can_interface text NOT NULL,
  started_at timestamptz,            -- the robot's last start
  first_seen timestamptz NOT NULL DEFAULT now(),
  last_seen timestamptz NOT NULL DEFAULT now(),
  last_heartbeat_state text,
  UNIQUE(store_instance, device_id));

CREATE TABLE device_states(
  device bigint NOT NULL REFERENCES devices(id),
  stamp timestamptz NOT NULL,
  state text NOT NULL,
  latched boolean NOT NULL,
  faults text[] NOT NULL,
  strap_closed boolean NOT NULL,
  buckle_powered boolean NOT NULL,
  pose_deg double precision[] NOT NULL,
  sample jsonb NOT NULL,
  PRIMARY KEY(device, stamp));

-- One row per session of a robot, made by whichever of its samples arrives first; the state
-- columns follow its newest SessionState.
CREATE TABLE sessions(
  device bigint NOT NULL REFERENCES devices(id),
  session_id bigint NOT NULL,
  patient_pseudonym text NOT NULL,
  state text,
  state_at timestamptz,
  cycle integer,
  cycles integer,
  elapsed_s double precision,
  PRIMARY KEY(device, session_id));

CREATE TABLE repetition_reports(
  device bigint NOT NULL,
  session_id bigint NOT NULL,
  idx integer NOT NULL,
  patient_pseudonym text NOT NULL,
  warmup boolean NOT NULL,
  paused boolean NOT NULL,
  rom_positive_deg double precision,
  rom_negative_deg double precision,
  peak_force_n double precision,
  constant_speed_fraction double precision,
  fluctuations integer NOT NULL,
  sparc double precision[] NOT NULL,
  ldlj double precision[] NOT NULL,
  max_tracking_error_mm double precision,
  duration_s double precision,
  ended_at timestamptz,
  session_started_at timestamptz,
  started_by text NOT NULL,
  profile text NOT NULL,
  motion text NOT NULL,
  amplitude_deg double precision,
  amplitude_neg_deg double precision,
  omega_max_deg_s double precision,
  sample jsonb NOT NULL,
  PRIMARY KEY(device, session_id, idx),
  FOREIGN KEY(device, session_id) REFERENCES sessions(device, session_id));

CREATE TABLE session_summaries(
  device bigint NOT NULL,
  session_id bigint NOT NULL,
  patient_pseudonym text NOT NULL,
  outcome text NOT NULL,
  profile text NOT NULL,
  motion text NOT NULL,
  amplitude_deg double precision,
  amplitude_neg_deg double precision,
  omega_max_deg_s double precision,
  cycles_planned integer NOT NULL,
  repetitions integer NOT NULL,
  duration_s double precision,
  rom_positive_deg double precision,
  rom_negative_deg double precision,
  peak_force_n double precision,
  mean_constant_speed_fraction double precision,   -- NULL: nothing to average
  mean_sparc double precision,
  fluctuations integer NOT NULL,
  max_tracking_error_mm double precision,
  safety_events integer NOT NULL,
  started_at timestamptz,
  ended_at timestamptz,
  started_by text NOT NULL,
  ramp_s double precision,
  hold_s double precision,
  warmup_cycles integer NOT NULL,
  planned_duration_s double precision,
  sample jsonb NOT NULL,
  PRIMARY KEY(device, session_id),
  FOREIGN KEY(device, session_id) REFERENCES sessions(device, session_id));

CREATE TABLE assessments(
  device bigint NOT NULL,
  session_id bigint NOT NULL,
  patient_pseudonym text NOT NULL,
  outcome text NOT NULL,
  motion text NOT NULL,
  torque_threshold_nm double precision,
  speed_deg_s double precision,
  directions jsonb NOT NULL,         -- [{direction, reached_deg, resistance_nm, stop}]
  started_at timestamptz,
  ended_at timestamptz,
  started_by text NOT NULL,
  sample jsonb NOT NULL,
  PRIMARY KEY(device, session_id),
  FOREIGN KEY(device, session_id) REFERENCES sessions(device, session_id));

-- A SafetyEvent carries no sequence number of its own (the IDL's type is final): an event is
-- the robot's publication instant with the loop time, hazard, action and leg, which a resend
-- repeats exactly.
CREATE TABLE safety_events(
  id bigserial PRIMARY KEY,
  device bigint NOT NULL REFERENCES devices(id),
  session_id bigint,                 -- NULL outside a session
  stamp timestamptz NOT NULL,
  t_s double precision NOT NULL,
  kind text NOT NULL,
  action text NOT NULL,
  leg integer,                       -- NULL: no single leg
  value double precision,
  "limit" double precision,
  unit text NOT NULL,
  sample jsonb NOT NULL);
CREATE UNIQUE INDEX safety_events_identity
  ON safety_events(device, stamp, t_s, kind, action, coalesce(leg, 0));
CREATE INDEX safety_events_by_session ON safety_events(device, session_id);

-- A resend that differs from the row first written: both values, for a person to look at.
CREATE TABLE conflicts(
  id bigserial PRIMARY KEY,
  at timestamptz NOT NULL DEFAULT now(),
  topic text NOT NULL,
  device bigint REFERENCES devices(id),
  stored jsonb NOT NULL,
  received jsonb NOT NULL);
)sql",
                                                    R"sql(
-- The robots' outboxes (issue 29): a safety event is keyed by its robot (its store instance,
-- through devices.id) and the sequence number of that robot's outbox, which no two events
-- share; the publication instant with the loop time, hazard, action and leg was a guess at
-- an identity. Rows written before keep a NULL seq.
ALTER TABLE safety_events ADD COLUMN seq bigint;
DROP INDEX safety_events_identity;
CREATE UNIQUE INDEX safety_events_by_seq ON safety_events(device, seq);
)sql",
                                                    R"sql(
-- The active sessions' results (issue 29), from the robots' outboxes: a StrengthReport is one
-- row per session, and each of its contractions or strokes one row keyed by its position in
-- the report (StrengthResult.index counts per direction in an isometric session, so it is not
-- a key). NaN on DDS ("not measured by this mode") is NULL.
CREATE TABLE strength_reports(
  device bigint NOT NULL,
  session_id bigint NOT NULL,
  patient_pseudonym text NOT NULL,
  outcome text NOT NULL,
  end_reason text NOT NULL,
  mode text NOT NULL,
  motion text NOT NULL,
  side text NOT NULL,
  best_peak_positive_nm double precision,
  best_peak_negative_nm double precision,
  work_positive_j double precision,
  work_negative_j double precision,
  agonist_antagonist_ratio double precision,
  started_at timestamptz,
  ended_at timestamptz,
  started_by text NOT NULL,
  sample jsonb NOT NULL,
  PRIMARY KEY(device, session_id),
  FOREIGN KEY(device, session_id) REFERENCES sessions(device, session_id));

CREATE TABLE strength_results(
  device bigint NOT NULL,
  session_id bigint NOT NULL,
  position integer NOT NULL,         -- 1, 2, ... in the report's order
  idx integer NOT NULL,              -- StrengthResult.index
  direction text NOT NULL,
  contraction text NOT NULL,         -- isokinetic: concentric or eccentric; isometric: ''
  peak_nm double precision,
  mean_nm double precision,
  duration_s double precision,
  at_device_limit boolean NOT NULL,
  time_to_peak_s double precision,
  angle_deg double precision,
  angle_error_deg double precision,
  work_j double precision,
  mean_power_w double precision,
  mean_speed_deg_s double precision,
  PRIMARY KEY(device, session_id, position),
  FOREIGN KEY(device, session_id) REFERENCES strength_reports(device, session_id));
)sql",
                                                    R"sql(
-- A robot's live state (issue 29, "a robot that never comes back"): the arrival (this
-- service's clock) of its last heartbeat, and since when it is offline (NULL: online). A robot
-- silent for longer than [service] offline_after_s is offline since its last heartbeat; its
-- last DeviceState, heartbeat state and session state stay as they were (nothing made up).
ALTER TABLE devices ADD COLUMN last_heartbeat_at timestamptz;
ALTER TABLE devices ADD COLUMN offline_since timestamptz;
UPDATE devices SET last_heartbeat_at = last_seen WHERE last_heartbeat_state IS NOT NULL;
CREATE INDEX device_states_newest ON device_states(device, stamp DESC);

-- Each robot, its liveness and its last known state: the newest DeviceState, and its newest
-- session (by its last SessionState) with the patient's pseudonym.
CREATE VIEW device_live AS
SELECT d.id AS device, d.device_id, d.store_instance, d.model, d.software_version, d.mode,
       d.offline_since IS NULL AND d.last_heartbeat_at IS NOT NULL AS online,
       d.offline_since, d.last_heartbeat_at, d.last_heartbeat_state,
       st.stamp AS state_stamp, st.state, st.latched, st.faults, st.strap_closed,
       st.buckle_powered,
       se.session_id, se.patient_pseudonym, se.state AS session_state,
       se.state_at AS session_state_at, se.cycle, se.cycles
FROM devices d
LEFT JOIN LATERAL (SELECT * FROM device_states WHERE device = d.id
                   ORDER BY stamp DESC LIMIT 1) st ON true
LEFT JOIN LATERAL (SELECT * FROM sessions WHERE device = d.id AND state_at IS NOT NULL
                   ORDER BY state_at DESC LIMIT 1) se ON true;
)sql",
                                                    R"sql(
-- Patients across robots (issue 29, docs/clinic.md): each clinic patient by clinic id (the
-- store instance that registered them and their id there), merged from every robot's changes
-- (ankle/clinic/patient_merge.hpp: limits the more restrictive unless changed with the merged
-- ones in view, any other field the last writer's by the clinic's hybrid logical clock), and
-- every change as it came, by its robot's outbox sequence, with what the merge made of it.
-- No name: the pseudonym only.
CREATE TABLE clinic_patients(
  id bigserial PRIMARY KEY,
  origin_instance uuid NOT NULL,
  local_id bigint NOT NULL,
  pseudonym text NOT NULL,
  affected_side text NOT NULL,
  goals jsonb NOT NULL,
  rom_limits_deg jsonb NOT NULL,
  force_limit_n double precision NOT NULL,
  clocks jsonb NOT NULL,             -- each field's stamp (patient_merge.hpp)
  updated_at timestamptz NOT NULL DEFAULT now(),
  UNIQUE(origin_instance, local_id));
CREATE INDEX clinic_patients_by_pseudonym ON clinic_patients(pseudonym);
CREATE TABLE clinic_patient_changes(
  id bigserial PRIMARY KEY,
  device bigint NOT NULL REFERENCES devices(id),
  seq bigint NOT NULL,
  clinic_patient bigint NOT NULL REFERENCES clinic_patients(id),
  hlc_physical_ms bigint NOT NULL,
  hlc_counter bigint NOT NULL,
  hlc_instance uuid NOT NULL,
  changed_by text NOT NULL,
  sample jsonb NOT NULL,
  outcome jsonb NOT NULL,
  received_at timestamptz NOT NULL DEFAULT now(),
  UNIQUE(device, seq));
CREATE INDEX clinic_patient_changes_by_patient
  ON clinic_patient_changes(clinic_patient, hlc_physical_ms, hlc_counter, hlc_instance);
)sql",
                                                    R"sql(
-- The same pseudonym registered on two robots while apart (docs/clinic.md, "The same pseudonym
-- on two robots"): two clinic patients, flagged as possible duplicates, until a therapist
-- confirms they are one person; then the one merged into the other names it (`merged_into`),
-- and its robots' changes go to that one. Its own changes and sessions stay as they were.
ALTER TABLE clinic_patients ADD COLUMN merged_into bigint REFERENCES clinic_patients(id);
ALTER TABLE clinic_patients ADD COLUMN merged_at timestamptz;
-- The robot that registered a clinic patient, as last seen.
CREATE FUNCTION clinic_origin_device(origin uuid) RETURNS text
  LANGUAGE sql STABLE AS $$
    SELECT coalesce((SELECT device_id FROM devices WHERE store_instance = origin
                     ORDER BY last_seen DESC LIMIT 1), '') $$;
-- Each clinic patient and the others of its pseudonym, none merged: possibly one person.
CREATE VIEW clinic_possible_duplicates AS
  SELECT a.id AS clinic_patient, b.id AS other, a.pseudonym,
         b.origin_instance AS other_origin_instance, b.local_id AS other_local_id,
         clinic_origin_device(b.origin_instance) AS other_robot
  FROM clinic_patients a JOIN clinic_patients b ON b.pseudonym = a.pseudonym AND b.id <> a.id
  WHERE a.merged_into IS NULL AND b.merged_into IS NULL;
)sql",
                                                    R"sql(
-- A session's ankle, the therapist's notes and the pain before and after (docs/clinic.md, "A
-- session's side, notes and pain"), from the robot's `session_notes` outbox records: the
-- newest by the robot's outbox sequence (`notes_seq`). The notes' bound is the robot's (bytes).
ALTER TABLE sessions ADD COLUMN side text;
ALTER TABLE sessions ADD COLUMN notes text CHECK (octet_length(notes) <= 4000);
ALTER TABLE sessions ADD COLUMN pain_before integer CHECK (pain_before BETWEEN 0 AND 10);
ALTER TABLE sessions ADD COLUMN pain_after integer CHECK (pain_after BETWEEN 0 AND 10);
ALTER TABLE sessions ADD COLUMN notes_seq bigint;
ALTER TABLE sessions ADD COLUMN notes_sample jsonb;
-- The details as the robots' samples name them, for a session's sample sent back to the robots
-- (its history) and the clinic's FHIR export; {} before its robot sent them.
CREATE FUNCTION clinical_details(of_device bigint, of_session bigint) RETURNS jsonb
  LANGUAGE sql STABLE AS $$
    SELECT coalesce((SELECT jsonb_build_object('side', side, 'notes', notes,
                                               'pain_before', pain_before,
                                               'pain_after', pain_after)
                     FROM sessions WHERE device = of_device AND session_id = of_session
                       AND notes_seq IS NOT NULL), '{}'::jsonb) $$;
)sql"};

int version_in(pqxx::transaction_base& t) {
  const pqxx::result r = t.exec(
      "SELECT coalesce(max(version), 0) FROM schema_migrations WHERE "
      "to_regclass('schema_migrations') IS NOT NULL");
  return r[0][0].as<int>();
}

}  // namespace

int schema_version() noexcept {
  return static_cast<int>(kMigrations.size());
}

int database_schema_version(pqxx::connection& connection) {
  pqxx::work w(connection);
  if (w.exec("SELECT to_regclass('schema_migrations') IS NULL")[0][0].as<bool>()) return 0;
  return version_in(w);
}

int migrate(pqxx::connection& connection) {
  int found = -1;
  for (;;) {
    pqxx::work w(connection);
    // Held to the end of this transaction: a second service waits, then finds the migration
    // done (even the table's creation, which two at once would race on).
    w.exec("SELECT pg_advisory_xact_lock(7406202907)");
    w.exec(
        "CREATE TABLE IF NOT EXISTS schema_migrations("
        "version integer PRIMARY KEY, applied_at timestamptz NOT NULL DEFAULT now())");
    const int version = version_in(w);
    if (found < 0) found = version;
    if (version > schema_version())
      throw SchemaTooNew("the records database is at schema version " + std::to_string(version) +
                         ", newer than this ankle-records (" + std::to_string(schema_version()) +
                         "): upgrade ankle-records, or restore a backup of the older database");
    if (version == schema_version()) return found;
    w.exec(kMigrations[static_cast<std::size_t>(version)]);
    w.exec_params("INSERT INTO schema_migrations(version) VALUES ($1)", version + 1);
    w.commit();
  }
}

}  // namespace ankle::clinic
