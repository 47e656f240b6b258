// The clinic view's questions to the records database (clinic_view.cpp), each answered by
// PostgreSQL as one JSON document: the SQL says which rows, and json_agg their JSON.
#pragma once

namespace ankle::clinic::queries {

/// Every robot row and its live state (device_live), online ones first, then by device id.
inline constexpr const char* kRobots = R"sql(
SELECT coalesce(json_agg(json_build_object(
  'device_id', device_id, 'store_instance', store_instance, 'model', model,
  'software_version', software_version, 'online', online,
  'offline_since', extract(epoch FROM offline_since),
  'last_heartbeat_unix_s', extract(epoch FROM last_heartbeat_at),
  'heartbeat_state', last_heartbeat_state, 'state', state, 'latched', latched,
  'faults', coalesce(to_json(faults), '[]'::json),
  'state_unix_s', extract(epoch FROM state_stamp),
  'session', CASE WHEN session_id IS NULL THEN NULL ELSE json_build_object(
    'id', session_id, 'patient_pseudonym', patient_pseudonym, 'state', session_state,
    'state_unix_s', extract(epoch FROM session_state_at), 'cycle', cycle, 'cycles', cycles)
  END) ORDER BY NOT online, device_id, device), '[]'::json)
FROM device_live
)sql";

/// The sessions of the day that holds $1 (Unix s) in the time zone $2, across robots: each
/// session's last state, its side, notes and pain (null until its robot sent them) and, once it
/// ended, its summary's outcome and figures.
inline constexpr const char* kSessionsOfDay = R"sql(
SELECT coalesce(json_agg(json_build_object(
  'device_id', d.device_id, 'session_id', s.session_id,
  'patient_pseudonym', s.patient_pseudonym, 'state', s.state,
  'state_unix_s', extract(epoch FROM s.state_at), 'cycle', s.cycle, 'cycles', s.cycles,
  'started_unix_s', extract(epoch FROM coalesce(m.started_at, s.state_at)),
  'outcome', m.outcome, 'repetitions', m.repetitions,
  'rom_positive_deg', m.rom_positive_deg, 'rom_negative_deg', m.rom_negative_deg,
  'side', s.side, 'notes', s.notes, 'pain_before', s.pain_before, 'pain_after', s.pain_after)
  ORDER BY coalesce(m.started_at, s.state_at), d.device_id, s.session_id), '[]'::json)
FROM sessions s JOIN devices d ON d.id = s.device
LEFT JOIN session_summaries m ON m.device = s.device AND m.session_id = s.session_id
WHERE coalesce(m.started_at, s.state_at) >= (date_trunc('day', to_timestamp($1) AT TIME ZONE $2) AT TIME ZONE $2)
  AND coalesce(m.started_at, s.state_at) < ((date_trunc('day', to_timestamp($1) AT TIME ZONE $2) + interval '1 day') AT TIME ZONE $2)
)sql";

/// Every patient (pseudonym) the record holds, with their sessions and robots, and where the
/// pseudonym was registered on two robots apart (docs/clinic.md, "The same pseudonym on two
/// robots") its clinic patients, possibly one person, until a therapist confirms they are.
inline constexpr const char* kPatients = R"sql(
SELECT coalesce(json_agg(p ORDER BY p.patient_pseudonym), '[]'::json) FROM (
  SELECT n.patient_pseudonym, coalesce(s.sessions, 0) AS sessions,
         coalesce(s.robots, 0) AS robots, s.last_session_unix_s,
         coalesce((SELECT json_agg(json_build_object(
                     'clinic_id', json_build_object('origin_instance', c.origin_instance,
                                                    'local_id', c.local_id),
                     'robot', clinic_origin_device(c.origin_instance)) ORDER BY c.id)
                   FROM clinic_patients c WHERE c.pseudonym = n.patient_pseudonym AND EXISTS (
                     SELECT 1 FROM clinic_possible_duplicates d WHERE d.clinic_patient = c.id)),
                  '[]'::json) AS possible_duplicates
  FROM (SELECT patient_pseudonym FROM session_summaries
        UNION SELECT pseudonym FROM clinic_possible_duplicates) n
  LEFT JOIN (SELECT s.patient_pseudonym, count(*) AS sessions,
                    count(DISTINCT d.device_id) AS robots,
                    extract(epoch FROM max(s.started_at)) AS last_session_unix_s
             FROM session_summaries s JOIN devices d ON d.id = s.device
             GROUP BY s.patient_pseudonym) s USING (patient_pseudonym)) p
)sql";

/// One patient's ($1) sessions over all robots, oldest first: the figures the tablet's history
/// charts (web/js/history.js) draw.
inline constexpr const char* kProgress = R"sql(
SELECT coalesce(json_agg(json_build_object(
  'device_id', d.device_id, 'session_id', s.session_id, 'outcome', s.outcome,
  'started_unix_s', extract(epoch FROM s.started_at),
  'ended_unix_s', extract(epoch FROM s.ended_at), 'profile', s.profile, 'motion', s.motion,
  'repetitions', s.repetitions, 'rom_positive_deg', s.rom_positive_deg,
  'rom_negative_deg', s.rom_negative_deg, 'peak_force_n', s.peak_force_n,
  'mean_sparc', s.mean_sparc, 'mean_constant_speed_fraction', s.mean_constant_speed_fraction,
  'safety_events', s.safety_events, 'side', x.side, 'notes', x.notes,
  'pain_before', x.pain_before, 'pain_after', x.pain_after)
  ORDER BY s.started_at, d.device_id, s.session_id), '[]'::json)
FROM session_summaries s JOIN devices d ON d.id = s.device
LEFT JOIN sessions x ON x.device = s.device AND x.session_id = s.session_id
WHERE s.patient_pseudonym = $1
)sql";

}  // namespace ankle::clinic::queries
