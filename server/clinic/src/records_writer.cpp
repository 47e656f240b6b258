// Robot samples into the records database, exactly once (records_writer.hpp), in the caller's
// transaction (a batch) or in one of their own. Each topic's row is
// made in SQL from the sample's JSON itself ($2, the JSONB `s`), so that the mapping of a field
// to its column is written once, beside the schema's names; the device's row id is $1.
#include "ankle/clinic/records_writer.hpp"

#include <array>
#include <chrono>
#include <iostream>
#include <optional>
#include <pqxx/result>
#include <pqxx/transaction>
#include <stdexcept>

#include "clinic_patients.hpp"
#include "same_person.hpp"
#include "session_notes.hpp"

namespace ankle::clinic {
namespace {

constexpr const char* kSample = " FROM (SELECT $2::jsonb AS s) AS x ";

/// A topic whose every sample is one row, keyed by what the sample says.
struct KeyedTopic {
  const char* topic = nullptr;
  const char* table = nullptr;
  bool of_a_session = false;  ///< its rows belong to a row of `sessions`
  const char* columns = nullptr;
  const char* values = nullptr;  ///< SQL expressions over `s`, one per column
  const char* key = nullptr;     ///< the row's key over `t` (the table) and `s`
  /// Its rows are keyed by the robot's outbox sequence number ($3): the sample itself has no
  /// key that a robot could not repeat.
  bool sequenced = false;
  /// The rows of the sample's parts (over $1 and $2), made in the transaction that made its
  /// own row: they are the sample's, so a resend is judged by the sample's row alone.
  const char* parts = nullptr;
};

constexpr std::array<KeyedTopic, 6> kKeyedTopics = {{
    {"ankle_rehab_DeviceState", "device_states", false,
     "stamp, state, latched, faults, strap_closed, buckle_powered, pose_deg",
     "to_timestamp((s->>'stamp_unix_s')::float8), s->>'state', (s->>'latched')::boolean, "
     "json_texts(s->'faults'), (s->>'strap_closed')::boolean, (s->>'buckle_powered')::boolean, "
     "json_float8s(s->'pose_deg')",
     "t.stamp = to_timestamp((s->>'stamp_unix_s')::float8)", false},
    {"ankle_rehab_RepetitionReport", "repetition_reports", true,
     "session_id, idx, patient_pseudonym, warmup, paused, rom_positive_deg, rom_negative_deg, "
     "peak_force_n, constant_speed_fraction, fluctuations, sparc, ldlj, max_tracking_error_mm, "
     "duration_s, ended_at, session_started_at, started_by, profile, motion, amplitude_deg, "
     "amplitude_neg_deg, omega_max_deg_s",
     "(s->>'session_id')::bigint, (s->>'index')::integer, s->>'patient_pseudonym', "
     "(s->>'warmup')::boolean, (s->>'paused')::boolean, (s->>'rom_positive_deg')::float8, "
     "(s->>'rom_negative_deg')::float8, (s->>'peak_force_n')::float8, "
     "(s->>'constant_speed_fraction')::float8, (s->>'fluctuations')::integer, "
     "json_float8s(s->'sparc'), json_float8s(s->'ldlj'), (s->>'max_tracking_error_mm')::float8, "
     "(s->>'duration_s')::float8, unix_time((s->>'ended_unix_s')::float8), "
     "unix_time((s->>'session_started_unix_s')::float8), s->>'started_by', s->>'profile', "
     "s->>'motion', (s->>'amplitude_deg')::float8, (s->>'amplitude_neg_deg')::float8, "
     "(s->>'omega_max_deg_s')::float8",
     "t.session_id = (s->>'session_id')::bigint AND t.idx = (s->>'index')::integer", false},
    {"ankle_rehab_SessionSummary", "session_summaries", true,
     "session_id, patient_pseudonym, outcome, profile, motion, amplitude_deg, amplitude_neg_deg, "
     "omega_max_deg_s, cycles_planned, repetitions, duration_s, rom_positive_deg, "
     "rom_negative_deg, peak_force_n, mean_constant_speed_fraction, mean_sparc, fluctuations, "
     "max_tracking_error_mm, safety_events, started_at, ended_at, started_by, ramp_s, hold_s, "
     "warmup_cycles, planned_duration_s",
     "(s->>'session_id')::bigint, s->>'patient_pseudonym', s->>'outcome', s->>'profile', "
     "s->>'motion', (s->>'amplitude_deg')::float8, (s->>'amplitude_neg_deg')::float8, "
     "(s->>'omega_max_deg_s')::float8, (s->>'cycles_planned')::integer, "
     "(s->>'repetitions')::integer, (s->>'duration_s')::float8, "
     "(s->>'rom_positive_deg')::float8, (s->>'rom_negative_deg')::float8, "
     "(s->>'peak_force_n')::float8, (s->>'mean_constant_speed_fraction')::float8, "
     "(s->>'mean_sparc')::float8, (s->>'fluctuations')::integer, "
     "(s->>'max_tracking_error_mm')::float8, (s->>'safety_events')::integer, "
     "unix_time((s->>'started_unix_s')::float8), unix_time((s->>'ended_unix_s')::float8), "
     "s->>'started_by', (s->>'ramp_s')::float8, (s->>'hold_s')::float8, "
     "(s->>'warmup_cycles')::integer, (s->>'planned_duration_s')::float8",
     "t.session_id = (s->>'session_id')::bigint", false},
    {"ankle_rehab_Assessment", "assessments", true,
     "session_id, patient_pseudonym, outcome, motion, torque_threshold_nm, speed_deg_s, "
     "directions, started_at, ended_at, started_by",
     "(s->>'session_id')::bigint, s->>'patient_pseudonym', s->>'outcome', s->>'motion', "
     "(s->>'torque_threshold_nm')::float8, (s->>'speed_deg_s')::float8, s->'directions', "
     "unix_time((s->>'started_unix_s')::float8), unix_time((s->>'ended_unix_s')::float8), "
     "s->>'started_by'",
     "t.session_id = (s->>'session_id')::bigint", false},
    {"ankle_rehab_SafetyEvent", "safety_events", false,
     "seq, session_id, stamp, t_s, kind, action, leg, value, \"limit\", unit",
     "$3::bigint, nullif((s->>'session_id')::bigint, 0), "
     "to_timestamp((s->>'stamp_unix_s')::float8), (s->>'t_s')::float8, s->>'kind', "
     "s->>'action', nullif((s->>'leg')::integer, 0), (s->>'value')::float8, "
     "(s->>'limit')::float8, s->>'unit'",
     "t.seq = $3::bigint", true},
    {"ankle_rehab_StrengthReport", "strength_reports", true,
     "session_id, patient_pseudonym, outcome, end_reason, mode, motion, side, "
     "best_peak_positive_nm, best_peak_negative_nm, work_positive_j, work_negative_j, "
     "agonist_antagonist_ratio, started_at, ended_at, started_by",
     "(s->>'session_id')::bigint, s->>'patient_pseudonym', s->>'outcome', s->>'end_reason', "
     "s->>'mode', s->>'motion', s->>'side', (s->>'best_peak_positive_nm')::float8, "
     "(s->>'best_peak_negative_nm')::float8, (s->>'work_positive_j')::float8, "
     "(s->>'work_negative_j')::float8, (s->>'agonist_antagonist_ratio')::float8, "
     "unix_time((s->>'started_unix_s')::float8), unix_time((s->>'ended_unix_s')::float8), "
     "s->>'started_by'",
     "t.session_id = (s->>'session_id')::bigint", false,
     "INSERT INTO strength_results(device, session_id, position, idx, direction, contraction, "
     "peak_nm, mean_nm, duration_s, at_device_limit, time_to_peak_s, angle_deg, "
     "angle_error_deg, work_j, mean_power_w, mean_speed_deg_s) "
     "SELECT $1, (s->>'session_id')::bigint, p, (r->>'index')::integer, r->>'direction', "
     "r->>'contraction', (r->>'peak_nm')::float8, (r->>'mean_nm')::float8, "
     "(r->>'duration_s')::float8, (r->>'at_device_limit')::boolean, "
     "(r->>'time_to_peak_s')::float8, (r->>'angle_deg')::float8, "
     "(r->>'angle_error_deg')::float8, (r->>'work_j')::float8, (r->>'mean_power_w')::float8, "
     "(r->>'mean_speed_deg_s')::float8 FROM (SELECT $2::jsonb AS s) AS x, "
     "jsonb_array_elements(s->'results') WITH ORDINALITY AS e(r, p)"},
}};

const KeyedTopic* keyed_topic(const std::string& topic) {
  for (const KeyedTopic& k : kKeyedTopics)
    if (topic == k.topic) return &k;
  return nullptr;
}

std::string insert_name(const KeyedTopic& k) {
  return std::string("insert_") + k.table;
}
std::string match_name(const KeyedTopic& k) {
  return std::string("match_") + k.table;
}
std::string parts_name(const KeyedTopic& k) {
  return std::string("parts_") + k.table;
}

const std::string kIdentityTopic = "ankle_rehab_DeviceIdentity2";
const std::string kHeartbeatTopic = "ankle_rehab_Heartbeat";
const std::string kSessionStateTopic = "ankle_rehab_SessionState";
const std::string kDeviceStateTopic = "ankle_rehab_DeviceState";
const std::string kOutboxTopic = "ankle_rehab_OutboxRecord";

}  // namespace

const char* to_string(WriteResult result) noexcept {
  switch (result) {
    case WriteResult::inserted:
      return "inserted";
    case WriteResult::duplicate:
      return "duplicate";
    case WriteResult::conflict:
      return "conflict";
    case WriteResult::updated:
      return "updated";
    case WriteResult::unknown_device:
      return "unknown_device";
    case WriteResult::ignored:
      return "ignored";
  }
  return "?";
}

const std::vector<std::string>& recorded_topics() {
  // A robot's records come in its OutboxRecords only, each acknowledged after its commit:
  // their own topics' TRANSIENT_LOCAL histories would only repeat them.
  static const std::vector<std::string> kTopics = {kIdentityTopic, kHeartbeatTopic,
                                                   kDeviceStateTopic, kOutboxTopic};
  return kTopics;
}

RecordsWriter::RecordsWriter(pqxx::connection& connection) : connection_(&connection) {
  prepare(connection);
}

void RecordsWriter::prepare(pqxx::connection& connection) {
  connection_ = &connection;
  for (const KeyedTopic& k : kKeyedTopics) {
    connection.prepare(insert_name(k), std::string("INSERT INTO ") + k.table + "(device, " +
                                           k.columns + ", sample) SELECT $1, " + k.values + ", s" +
                                           kSample + "ON CONFLICT DO NOTHING RETURNING 1");
    connection.prepare(match_name(k), std::string("SELECT t.sample = s, t.sample::text FROM ") +
                                          k.table + " AS t, (SELECT $2::jsonb AS s) AS x " +
                                          "WHERE t.device = $1 AND " + k.key);
    if (k.parts != nullptr) connection.prepare(parts_name(k), k.parts);
  }
  connection.prepare(
      "identity",
      std::string(
          "INSERT INTO devices(store_instance, device_id, model, software_version, mode, "
          "can_interface, started_at) SELECT (s->>'store_instance')::uuid, s->>'device_id', "
          "s->>'model', "
          "s->>'software_version', s->>'mode', s->>'can_interface', "
          "unix_time((s->>'started_unix_s')::float8)") +
          " FROM (SELECT $1::jsonb AS s) AS x ON CONFLICT (store_instance, device_id) DO UPDATE "
          "SET model = excluded.model, software_version = excluded.software_version, "
          "mode = excluded.mode, can_interface = excluded.can_interface, "
          "started_at = excluded.started_at, last_seen = now() RETURNING id");
  // A heartbeat that arrives is the robot online again (docs/clinic.md, its live state).
  connection.prepare("heartbeat",
                     "UPDATE devices SET last_seen = now(), last_heartbeat_state = $2, "
                     "last_heartbeat_at = to_timestamp($3::float8), offline_since = NULL "
                     "WHERE id = $1");
  // Its last heartbeat's exact arrival (the writes in between are at most every 5 s); its
  // heartbeat state and DeviceState stay as they were.
  connection.prepare("offline",
                     "UPDATE devices SET last_heartbeat_at = to_timestamp($2::float8), "
                     "offline_since = to_timestamp($2::float8) WHERE id = $1");
  connection.prepare("last_heartbeat",
                     "UPDATE devices SET last_heartbeat_at = to_timestamp($2::float8) "
                     "WHERE id = $1 AND offline_since IS NULL");
  // A re-imaged robot's old row never beats again: it is offline since its last heartbeat.
  connection.prepare("superseded",
                     "UPDATE devices SET offline_since = coalesce(last_heartbeat_at, last_seen) "
                     "WHERE device_id = $1 AND id <> $2 AND offline_since IS NULL");
  connection.prepare("online_devices",
                     "SELECT id, extract(epoch FROM last_heartbeat_at)::float8 FROM devices "
                     "WHERE offline_since IS NULL AND last_heartbeat_at IS NOT NULL");
  connection.prepare("session",
                     "INSERT INTO sessions(device, session_id, patient_pseudonym) "
                     "VALUES ($1, $2, $3) ON CONFLICT DO NOTHING");
  connection.prepare("session_pseudonym",
                     "SELECT patient_pseudonym FROM sessions WHERE device = $1 AND "
                     "session_id = $2");
  connection.prepare(
      "session_state",
      std::string("UPDATE sessions SET state = s->>'state', "
                  "state_at = to_timestamp((s->>'stamp_unix_s')::float8), "
                  "cycle = (s->>'cycle')::integer, cycles = (s->>'cycles')::integer, "
                  "elapsed_s = (s->>'elapsed_s')::float8") +
          kSample +
          "WHERE device = $1 AND session_id = (s->>'session_id')::bigint AND "
          "(state_at IS NULL OR state_at < to_timestamp((s->>'stamp_unix_s')::float8)) "
          "RETURNING 1");
  prepare_patient_changes(connection);
  prepare_same_person(connection);
  prepare_session_notes(connection);
  // The same differing resend again (on the next reconnect) is one conflict, not one more.
  connection.prepare("conflict",
                     "INSERT INTO conflicts(topic, device, stored, received) "
                     "SELECT $1, $2, $3::jsonb, $4::jsonb WHERE NOT EXISTS (SELECT 1 FROM "
                     "conflicts WHERE topic = $1 AND device = $2 AND received = $4::jsonb)");
}

bool RecordsWriter::writes_alone(const std::string& topic, const nlohmann::json& sample) {
  if (topic == kIdentityTopic) return true;
  if (topic != kOutboxTopic || !sample.is_object()) return false;
  const std::string record_topic = sample.value("topic", std::string());
  return record_topic == kPatientChangeTopic || record_topic == kSamePersonTopic;
}

WriteResult RecordsWriter::write(const std::string& topic, const nlohmann::json& sample) {
  if (writes_alone(topic, sample)) return dispatch(nullptr, topic, sample);
  pqxx::work w(*connection_);
  const WriteResult result = dispatch(&w, topic, sample);
  w.commit();
  return result;
}

WriteResult RecordsWriter::write(pqxx::work& w, const std::string& topic,
                                 const nlohmann::json& sample) {
  if (writes_alone(topic, sample))
    throw std::logic_error("a sample of " + topic + " is written in a transaction of its own");
  return dispatch(&w, topic, sample);
}

WriteResult RecordsWriter::dispatch(pqxx::work* w, const std::string& topic,
                                    const nlohmann::json& sample) {
  if (!sample.is_object() || !sample.contains("device_id") || !sample["device_id"].is_string())
    return WriteResult::ignored;  // a liveliness change: {"liveliness":{..}}
  if (topic == kIdentityTopic) return write_identity(sample);
  const auto device = devices_.find(sample["device_id"].get<std::string>());
  if (device == devices_.end()) return WriteResult::unknown_device;
  if (topic == kOutboxTopic) return write_outbox_record(w, device->second, sample);
  if (topic == kHeartbeatTopic)
    return write_heartbeat(*w, device->second, sample.value("state", std::string()),
                           std::chrono::system_clock::now());
  if (topic == kSessionStateTopic) return write_session_state(*w, device->second, sample);
  return write_keyed(*w, topic, device->second, sample, std::nullopt);
}

WriteResult RecordsWriter::write_outbox_record(pqxx::work* w, std::int64_t device,
                                               const nlohmann::json& record) {
  const std::string& device_id = record.at("device_id").get_ref<const std::string&>();
  // A record of another store than the identity's (this device id re-imaged since): not this
  // device row's; its robot, if it still runs, sends it again under its own identity.
  if (record.at("store_instance").get<std::string>() != instances_.at(device_id))
    return WriteResult::ignored;
  const nlohmann::json sample = nlohmann::json::parse(record.at("sample_json").get<std::string>());
  const std::string topic = record.at("topic").get<std::string>();
  // A patient's clinic record names the patient, not the robot (the record's robot sent it).
  // Its own transaction (clinic_patients.cpp, same_person.cpp): writes_alone() keeps it out of
  // a batch.
  if (topic == kPatientChangeTopic)
    return write_patient_change(*connection_, device, record.at("seq").get<std::int64_t>(), sample);
  if (topic == kSamePersonTopic)
    return write_same_person(*connection_, device, record.at("seq").get<std::int64_t>(), sample);
  if (w == nullptr)
    throw std::logic_error("an outbox record of " + topic + " without a transaction");
  // Outbox-only too, from the robot's store, which names no device: the record's robot's.
  if (topic == kSessionNotesTopic)
    return write_session_notes(*w, device, record.at("seq").get<std::int64_t>(), sample);
  if (!sample.is_object() || sample.value("device_id", std::string()) != device_id)
    throw std::invalid_argument("an outbox record's sample names another device");
  if (topic == kSessionStateTopic) return write_session_state(*w, device, sample);
  if (keyed_topic(topic) == nullptr || topic == kDeviceStateTopic)
    throw std::invalid_argument("an outbox record of topic '" + topic +
                                "', which the record does not keep");
  return write_keyed(*w, topic, device, sample, record.at("seq").get<std::int64_t>());
}

WriteResult RecordsWriter::write_identity(const nlohmann::json& sample) {
  if (sample.value("store_instance", std::string()).empty()) {
    // No store (`ankled run`): its session ids name nothing durable, so nothing is recorded.
    std::cerr << "ankle-records: " << sample["device_id"].get<std::string>()
              << " keeps no store (no store instance): its samples are not recorded" << std::endl;
    return WriteResult::ignored;
  }
  pqxx::work w(*connection_);
  const pqxx::result r = w.exec_prepared("identity", sample.dump());
  const auto row = r[0][0].as<std::int64_t>();
  w.exec_prepared("superseded", sample["device_id"].get<std::string>(), row);
  w.commit();
  devices_[sample["device_id"].get<std::string>()] = row;
  instances_[sample["device_id"].get<std::string>()] = sample["store_instance"].get<std::string>();
  return WriteResult::updated;
}

namespace {
double unix_s(std::chrono::system_clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}
}  // namespace

WriteResult RecordsWriter::write_heartbeat(std::int64_t device, const std::string& state,
                                           std::chrono::system_clock::time_point arrival) {
  pqxx::work w(*connection_);
  const WriteResult result = write_heartbeat(w, device, state, arrival);
  w.commit();
  return result;
}

WriteResult RecordsWriter::write_heartbeat(pqxx::work& w, std::int64_t device,
                                           const std::string& state,
                                           std::chrono::system_clock::time_point arrival) {
  w.exec_prepared("heartbeat", device, state, unix_s(arrival));
  return WriteResult::updated;
}

void RecordsWriter::mark_offline(std::int64_t device,
                                 std::chrono::system_clock::time_point last_heartbeat) {
  pqxx::work w(*connection_);
  w.exec_prepared("offline", device, unix_s(last_heartbeat));
  w.commit();
}

void RecordsWriter::write_last_heartbeat(std::int64_t device,
                                         std::chrono::system_clock::time_point arrival) {
  pqxx::work w(*connection_);
  w.exec_prepared("last_heartbeat", device, unix_s(arrival));
  w.commit();
}

std::vector<std::pair<std::int64_t, std::chrono::system_clock::time_point>>
RecordsWriter::online_devices() {
  pqxx::read_transaction r(*connection_);
  std::vector<std::pair<std::int64_t, std::chrono::system_clock::time_point>> online;
  for (const auto& row : r.exec_prepared("online_devices"))
    online.emplace_back(row[0].as<std::int64_t>(),
                        std::chrono::system_clock::time_point(
                            std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                std::chrono::duration<double>(row[1].as<double>()))));
  return online;
}

namespace {

/// Makes the session's row (from whichever of its samples comes first); a sample naming
/// another patient than the row is a conflict.
bool ensure_session(pqxx::work& w, std::int64_t device, const nlohmann::json& sample,
                    std::string& stored_pseudonym) {
  const auto session_id = sample.at("session_id").get<std::int64_t>();
  const auto pseudonym = sample.at("patient_pseudonym").get<std::string>();
  w.exec_prepared("session", device, session_id, pseudonym);
  stored_pseudonym = w.exec_prepared("session_pseudonym", device, session_id)[0][0].c_str();
  return stored_pseudonym == pseudonym;
}

void record_conflict(pqxx::work& w, const std::string& topic, std::int64_t device,
                     const std::string& stored, const std::string& received) {
  w.exec_prepared("conflict", topic, device, stored, received);
  std::cerr << "ankle-records: conflict on " << topic << " (device row " << device << "): kept "
            << stored << ", received " << received << std::endl;
}

}  // namespace

WriteResult RecordsWriter::write_session_state(pqxx::work& w, std::int64_t device,
                                               const nlohmann::json& sample) {
  std::string stored;
  const std::string text = sample.dump();
  if (!ensure_session(w, device, sample, stored))
    record_conflict(w, kSessionStateTopic, device,
                    nlohmann::json{{"patient_pseudonym", stored}}.dump(), text);
  const bool moved = !w.exec_prepared("session_state", device, text).empty();
  return moved ? WriteResult::updated : WriteResult::duplicate;
}

WriteResult RecordsWriter::write_keyed(pqxx::work& w, const std::string& topic, std::int64_t device,
                                       const nlohmann::json& sample,
                                       std::optional<std::int64_t> seq) {
  const KeyedTopic* k = keyed_topic(topic);
  if (k == nullptr) return WriteResult::ignored;
  if (k->sequenced && !seq) return WriteResult::ignored;  // only from the outbox
  const std::string text = sample.dump();
  bool conflict = false;
  if (k->of_a_session) {
    std::string stored;
    if (!ensure_session(w, device, sample, stored)) {
      record_conflict(w, topic, device, nlohmann::json{{"patient_pseudonym", stored}}.dump(), text);
      conflict = true;
    }
  }
  WriteResult result = WriteResult::inserted;
  const auto exec = [&](const std::string& statement) {
    return k->sequenced ? w.exec_prepared(statement, device, text, *seq)
                        : w.exec_prepared(statement, device, text);
  };
  if (!exec(insert_name(*k)).empty()) {
    if (k->parts != nullptr) w.exec_prepared(parts_name(*k), device, text);
  } else {
    const pqxx::result match = exec(match_name(*k));
    if (match.empty()) throw std::logic_error(std::string("no row matched in ") + k->table);
    if (match[0][0].as<bool>()) {
      result = WriteResult::duplicate;
    } else {
      record_conflict(w, topic, device, match[0][1].c_str(), text);
      conflict = true;
    }
  }
  return conflict ? WriteResult::conflict : result;
}

}  // namespace ankle::clinic
