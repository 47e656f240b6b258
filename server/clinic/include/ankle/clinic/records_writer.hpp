// Writes one robot sample (a topic's sample as the JSON of ankle::dds::DdsSubscriber, every
// field by its IDL name; a robot's records come inside its OutboxRecords, with their outbox
// sequence numbers) into the clinic records database, in a transaction of its own or in the
// caller's (a batch of samples, one commit), and exactly once: a redelivered sample (an outbox's
// resend, a TRANSIENT_LOCAL history) finds its row and writes nothing; a resend that differs from
// the row first written is kept as a conflict with both values (first write wins). Writing is
// idempotent, so a write cut off by a lost connection or a kill is simply written again.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <pqxx/connection>
#include <pqxx/transaction>
#include <string>
#include <utility>
#include <vector>

namespace ankle::clinic {

enum class WriteResult {
  inserted,        ///< a new row
  duplicate,       ///< the same sample again: nothing written
  conflict,        ///< a differing resend: the first row kept, both values in `conflicts`
  updated,         ///< a session's state or a device's identity or liveliness moved on
  unknown_device,  ///< no identity seen yet for its device_id: hold it and retry after one
  ignored,         ///< a topic or sample the record does not keep (a liveliness change)
};

[[nodiscard]] const char* to_string(WriteResult result) noexcept;

/// The topics ankle-records reads, and so the records role's permissions
/// (scripts/dds-security-init.sh).
[[nodiscard]] const std::vector<std::string>& recorded_topics();

class RecordsWriter {
 public:
  /// Prepares the statements on `connection` (migrated to schema_version()).
  explicit RecordsWriter(pqxx::connection& connection);

  /// Throws pqxx::broken_connection when the database went away (nothing was committed, or
  /// the commit's outcome is unknown: writing the same sample again is correct either way),
  /// and std::invalid_argument for a sample lacking a field the record needs.
  WriteResult write(const std::string& topic, const nlohmann::json& sample);
  /// The same in `w`, which the caller commits (with the other samples of its batch); a write
  /// that throws may leave `w` aborted. Not for a sample that writes_alone().
  WriteResult write(pqxx::work& w, const std::string& topic, const nlohmann::json& sample);
  /// A robot's identity (the devices known here change with it), a patient change and a
  /// confirmation that two patients are one person (each merged in a transaction of its own)
  /// are written only by write(topic, sample).
  [[nodiscard]] static bool writes_alone(const std::string& topic, const nlohmann::json& sample);

  /// The devices' rows known so far, by device_id (the identity seen last for each).
  [[nodiscard]] const std::map<std::string, std::int64_t>& devices() const noexcept {
    return devices_;
  }

  /// After a reconnection: prepared statements belong to the old connection.
  void prepare(pqxx::connection& connection);

  /// The robot of row `device` beat at `arrival` (this service's clock): online, its
  /// heartbeat state `state`.
  WriteResult write_heartbeat(std::int64_t device, const std::string& state,
                              std::chrono::system_clock::time_point arrival);
  /// The same in `w`, which the caller commits.
  WriteResult write_heartbeat(pqxx::work& w, std::int64_t device, const std::string& state,
                              std::chrono::system_clock::time_point arrival);
  /// The robot of row `device` is silent: offline since `last_heartbeat`, the arrival of its
  /// last heartbeat. Its last states are left as they were.
  void mark_offline(std::int64_t device, std::chrono::system_clock::time_point last_heartbeat);
  /// The online robot of row `device` beat last at `arrival` (written on the service's way
  /// out); nothing else changes.
  void write_last_heartbeat(std::int64_t device, std::chrono::system_clock::time_point arrival);
  /// The device rows the database says are online, with their last heartbeats.
  [[nodiscard]] std::vector<std::pair<std::int64_t, std::chrono::system_clock::time_point>>
  online_devices();

 private:
  /// `w` null: a sample that writes_alone(), in transactions of its own.
  WriteResult dispatch(pqxx::work* w, const std::string& topic, const nlohmann::json& sample);
  WriteResult write_identity(const nlohmann::json& sample);
  WriteResult write_session_state(pqxx::work& w, std::int64_t device, const nlohmann::json& sample);
  WriteResult write_outbox_record(pqxx::work* w, std::int64_t device, const nlohmann::json& record);
  /// `seq`: the robot's outbox sequence number, where the record came in an OutboxRecord.
  WriteResult write_keyed(pqxx::work& w, const std::string& topic, std::int64_t device,
                          const nlohmann::json& sample, std::optional<std::int64_t> seq);

  pqxx::connection* connection_;
  std::map<std::string, std::int64_t> devices_;
  std::map<std::string, std::string> instances_;  ///< each device id's store instance
};

}  // namespace ankle::clinic
