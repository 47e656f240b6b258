// DDS for hospital systems (docs/dds.md): the device's topics published by a thread of their
// own, fed with the same typed notifications the WebSocket gets (ankle/session/
// notification.hpp, mapped to the IDL types field by field, no JSON in between), and a
// subscriber that hands every sample to a callback as a JSON text (ankle-dds-logger's lines,
// the tests). No Fast DDS type appears here: only ankle_dds's own sources compile Fast DDS.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ankle/session/notification.hpp"

namespace ankle::dds {

/// The most text a sample we write may carry (a ClinicPatient's record, an OutboxRecord's
/// sample): every sample then fits one UDP datagram (64 kB, less the RTPS and DDS Security
/// headers), never sent in fragments. Fast DDS 2.9's reader (Debian 12's) aborts the process on
/// a keyed sample that arrives in fragments (an assertion in DataReaderHistory's
/// update_instance_nts; fixed upstream in 2.10 by eProsima/Fast-DDS#4261): a 1 MB ClinicPatient
/// stopped every robot that read it. A writer refuses a longer text (docs/dds.md).
inline constexpr std::size_t kMaxSampleTextBytes = 60000;

/// The topic names: the qualified IDL type names with "::" as "_" ("ankle_rehab_DeviceState"),
/// valid for every DDS vendor (the DDS grammar allows letters, digits and "_" only).
[[nodiscard]] const std::vector<std::string>& topic_names();

/// The profile file shipped in idl/ (its loopback and network participant profiles), under the
/// install prefix or in the source tree (config::shipped_dds_profile_file()).
[[nodiscard]] std::string shipped_profile_file();

struct DdsOptions {
  int domain_id = 0;
  /// Fast DDS XML profiles to load; empty: shipped_profile_file(). The file named by
  /// FASTRTPS_DEFAULT_PROFILES_FILE is loaded by Fast DDS itself, before this one.
  std::string profile_file;
  /// Participant profile in that file: "ankle_loopback" (127.0.0.1 only) or "ankle_network";
  /// with security, "ankle_secure_loopback" or "ankle_secure_network".
  std::string participant_profile = "ankle_loopback";
  /// DDS Security: one role's directory of scripts/dds-security-init.sh (identity_ca.pem,
  /// cert.pem, key.pem, permissions_ca.pem, governance.p7s, permissions.p7s), checked before
  /// the participant starts; it needs a secure profile, and a secure profile needs it. Empty:
  /// plain DDS.
  std::string security_dir;
};

struct DeviceIdentity {
  std::string device_id, model = "3-UPRU/S ankle rehabilitation robot", software_version;
  std::string mode = "simulated";  ///< "simulated" or "hardware"
  std::string can_interface;
  /// The robot's store instance (store::Store::instance_uuid()), on DeviceIdentity2; "" where
  /// no store is kept.
  std::string store_instance;
};

struct PublisherStats {
  std::uint64_t samples_written = 0;
  std::uint64_t notifications_dropped = 0;  ///< telemetry dropped when the queue was full
  std::uint64_t write_errors = 0;
  std::uint64_t outbox_resent = 0;        ///< OutboxRecords published again, unacknowledged
  std::uint64_t outbox_acknowledged = 0;  ///< outbox entries the records service acknowledged
  std::uint64_t outbox_errors = 0;        ///< outbox reads or deletions that failed (a store error)
};

/// A record for the clinic's records service (docs/clinic.md, "The outbox"): what the robot's
/// outbox keeps and its OutboxRecord carries.
struct ClinicRecord {
  std::string topic;        ///< the record's DDS topic ("ankle_rehab_SessionSummary")
  std::string sample_json;  ///< its sample as JSON (every field by its IDL name)
};

/// The clinic record `n` makes: a session's state, repetition, summary, assessment (with its
/// torque-angle curves), strength report, a safety event or a storage warning; none for the
/// others. `device_id` keys it, `stamp_unix_s` stamps a type with a time of publication. The
/// robot's hub makes it beside the record's store writes, which keep it in the outbox in their
/// transaction (a transactional outbox: no crash keeps one without the other).
[[nodiscard]] std::optional<ClinicRecord> clinic_record(const session::Notification& n,
                                                        const std::string& device_id,
                                                        double stamp_unix_s);

/// The robot's outbox for the clinic's records service (docs/clinic.md), kept in its store
/// (the daemon adapts store::Store), which the hub fills in the records' own transactions
/// (clinic_record()): the publisher's thread publishes what comes new and pages through what is
/// unacknowledged to publish it again; acknowledgements arrive on Fast DDS's threads.
/// Thread-safe; each call may throw (a store error), which the publisher counts.
class Outbox {
 public:
  struct Entry {
    std::int64_t seq = 0;
    std::string topic, sample_json;
  };
  virtual ~Outbox() = default;
  /// The newest sequence number kept (0: none); what comes later is new.
  [[nodiscard]] virtual std::int64_t newest() = 0;
  /// Unacknowledged entries with seq > `after`, oldest first, at most `limit`.
  [[nodiscard]] virtual std::vector<Entry> pending(std::int64_t after, int limit) = 0;
  /// Forgets acknowledged entries; an unknown seq is no error.
  virtual void acknowledge(const std::vector<std::int64_t>& seqs) = 0;
  /// The entry `seq` was published again, unacknowledged: a load generator (bench/) tells its
  /// resent records from those sent once; a store has nothing to do.
  virtual void resent(std::int64_t /*seq*/) {}
  /// A clinic patient as the records service merged it (ClinicPatient: clinic id and its
  /// record's JSON), to import into the robot's store; from Fast DDS's threads.
  virtual void import_clinic_patient(const std::string& origin_instance, std::int64_t local_id,
                                     const std::string& record_json) = 0;
};

/// Publishes DeviceIdentity and DeviceIdentity2 once, then what notify() is given: telemetry
/// (batched into Telemetry, and DeviceState on every change of state, faults, strap or buckle), a
/// session's state, repetitions and end (SessionState, RepetitionReport, SessionSummary,
/// Assessment) and safety events and storage warnings (SafetyEvent), plus a Heartbeat twice a
/// second. notify() only queues: a slow or absent subscriber never holds up the caller.
/// With an outbox (a robot with a store), each record the outbox gains (clinic_record(), kept
/// by the hub with the record itself) is published as an OutboxRecord with its sequence number
/// once the notification that made it is handled; what the records service has not
/// acknowledged (OutboxAck, the robot's one subscription) is published again from the outbox,
/// at most kOutboxResendPerS a second, and only while an OutboxRecord reader is matched.
class DdsPublisher {
 public:
  static constexpr int kOutboxResendPerS = 200;
  /// Throws std::runtime_error naming the profile file, profile or domain when DDS cannot
  /// start. `outbox` (may be null) outlives the publisher.
  DdsPublisher(const DdsOptions& options, DeviceIdentity identity, Outbox* outbox = nullptr);
  ~DdsPublisher();
  DdsPublisher(const DdsPublisher&) = delete;
  DdsPublisher& operator=(const DdsPublisher&) = delete;

  /// Thread-safe, never blocks on DDS. Telemetry is dropped first when the queue is full.
  void notify(const session::Notification& notification);
  /// Waits (bounded) until everything queued is written and reliable readers acknowledged it:
  /// before a short-lived process exits.
  void flush(std::chrono::milliseconds timeout);
  [[nodiscard]] PublisherStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Subscribes to topics of a domain; every valid sample goes to on_sample as the text of one
/// JSON object (every field of its IDL type by its IDL name; NaN as null), from Fast DDS's
/// threads (one call at a time). A Heartbeat writer's liveliness changes go to on_sample too,
/// as {"liveliness":{"alive_count":..,"not_alive_count":..}} on that topic.
class DdsSubscriber {
 public:
  using OnSample = std::function<void(const std::string& topic, const std::string& sample_json)>;
  /// `topics` empty: all. Throws std::invalid_argument for an unknown topic name and
  /// std::runtime_error when DDS cannot start.
  DdsSubscriber(const DdsOptions& options, const std::vector<std::string>& topics,
                OnSample on_sample);
  ~DdsSubscriber();
  DdsSubscriber(const DdsSubscriber&) = delete;
  DdsSubscriber& operator=(const DdsSubscriber&) = delete;
  /// With security: the topics asked for that this participant's permissions do not grant
  /// (no reader was created for them).
  [[nodiscard]] const std::vector<std::string>& refused_topics() const noexcept;

 private:
  friend class OutboxAcknowledger;
  friend class ClinicPatientPublisher;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The records service's clinic patients (ClinicPatient, docs/clinic.md), published on a
/// subscriber's participant after each merge, TRANSIENT_LOCAL: every robot, joining whenever,
/// imports them. On a secured domain only the `records` role may publish them.
class ClinicPatientPublisher {
 public:
  /// Throws std::runtime_error when the writer cannot be made (the permissions do not grant
  /// publishing ClinicPatient). `subscriber` outlives it.
  explicit ClinicPatientPublisher(DdsSubscriber& subscriber);
  ~ClinicPatientPublisher();
  ClinicPatientPublisher(const ClinicPatientPublisher&) = delete;
  ClinicPatientPublisher& operator=(const ClinicPatientPublisher&) = delete;
  /// False when DDS refused it, or when `record_json` is longer than kMaxSampleTextBytes (not
  /// sent: it would arrive in fragments).
  bool publish(const std::string& origin_instance, std::int64_t local_id,
               const std::string& pseudonym, const std::string& record_json);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The records service's acknowledgements of robots' outbox records (OutboxAck, docs/clinic.md),
/// published on a subscriber's participant after the records are committed. On a secured domain
/// only the `records` role may publish them.
class OutboxAcknowledger {
 public:
  /// Throws std::runtime_error when the writer cannot be made (the permissions do not grant
  /// publishing OutboxAck). `subscriber` outlives it.
  explicit OutboxAcknowledger(DdsSubscriber& subscriber);
  ~OutboxAcknowledger();
  OutboxAcknowledger(const OutboxAcknowledger&) = delete;
  OutboxAcknowledger& operator=(const OutboxAcknowledger&) = delete;
  /// Acknowledges `seqs` of the robot (device id and store instance), in as many samples as
  /// their bound needs; false when DDS refused one (the robot sends those records again).
  bool acknowledge(const std::string& device_id, const std::string& store_instance,
                   const std::vector<std::int64_t>& seqs);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ankle::dds
