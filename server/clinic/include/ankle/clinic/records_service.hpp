// The records service (docs/clinic.md): a DDS subscriber to every robot's recorded topics
// whose listener only queues each sample (bounded), and a writer thread that writes them into
// PostgreSQL a batch per transaction (RecordsWriter, record_batch.hpp), reconnecting when the
// database goes away.
// A robot is known from its DeviceIdentity2 (device id and store instance): its other samples
// wait until that arrives. A robot's records come in its OutboxRecords; each is acknowledged
// (OutboxAck) once it is committed, or found already there, so that the robot forgets it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "ankle/clinic/records_config.hpp"

namespace ankle::clinic {

struct ServiceStats {
  std::uint64_t received = 0;      ///< samples taken from DDS
  std::uint64_t refused = 0;       ///< not queued: the queue was full
  std::uint64_t inserted = 0;      ///< new rows
  std::uint64_t duplicates = 0;    ///< redelivered samples that wrote nothing
  std::uint64_t conflicts = 0;     ///< differing resends (the first row kept)
  std::uint64_t updated = 0;       ///< identities, session states, liveliness
  std::uint64_t rejected = 0;      ///< samples the database refused (malformed)
  std::uint64_t reconnects = 0;    ///< database connections made again
  std::uint64_t held = 0;          ///< samples waiting for their robot's identity now
  std::uint64_t acknowledged = 0;  ///< outbox records acknowledged to their robots
};

class RecordsService {
 public:
  /// Connects to the database (refusing one with a newer schema: SchemaTooNew), migrates it,
  /// then joins the DDS domain. Throws with the reason when any of it fails.
  explicit RecordsService(const RecordsConfig& config);
  ~RecordsService();
  RecordsService(const RecordsService&) = delete;
  RecordsService& operator=(const RecordsService&) = delete;

  /// Leaves the domain and writes what is queued (for at most `drain_s`).
  void stop(double drain_s);
  [[nodiscard]] ServiceStats stats() const;
  /// The writer's transactions so far: "N (S samples, at most M in one), ms p50 A / p99 B /
  /// max C", each timed from its first statement to its commit's return.
  [[nodiscard]] std::string transaction_summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ankle::clinic
