// The records service's threads (records_service.hpp): DDS's listener queues, the writer
// thread writes what is queued a batch per transaction (record_batch.hpp), and a lost database
// is reconnected with the batch in hand written again (RecordsWriter's writes are idempotent).
#include "ankle/clinic/records_service.hpp"

#include <algorithm>
#include <atomic>
#include <iostream>
#include <map>
#include <pqxx/connection>
#include <pqxx/except>
#include <thread>
#include <vector>

#include "ankle/clinic/records_writer.hpp"
#include "ankle/clinic/schema.hpp"
#include "clinic_history.hpp"
#include "clinic_patients.hpp"
#include "live_states.hpp"
#include "record_batch.hpp"
#include "same_person.hpp"
#include "sample_queue.hpp"
#include "transaction_times.hpp"

namespace ankle::clinic {
namespace {

/// A robot's samples held until its identity arrives; beyond this many the oldest go.
constexpr std::size_t kHeldPerDevice = 4096;
/// How often the writer looks for robots gone silent.
constexpr auto kSilenceCheckInterval = std::chrono::milliseconds(250);
/// Acknowledgements are sent at the latest once this many wait (an OutboxAck holds 256).
constexpr std::size_t kAckBatch = 256;
constexpr auto kAckDelay = std::chrono::milliseconds(100);
/// At most this many samples in one transaction (all that is queued, up to it): bounded so
/// that a batch the database refuses, written again a sample at a time, stays short.
constexpr std::size_t kBatchLimit = 200;

void log_line(const std::string& text) {
  std::cerr << "ankle-records: " << text << std::endl;
}

}  // namespace

struct RecordsService::Impl {
  explicit Impl(const RecordsConfig& c)
      : config(c),
        queue(c.queue_capacity),
        connection(connect()),
        writer((migrate_logged(*connection), *connection)),
        live(std::chrono::milliseconds(c.offline_after_ms)) {
    // A robot the database says is online and that never beats again (it died while no
    // service ran) is offline since its last heartbeat, once the timeout has passed.
    const auto now = std::chrono::system_clock::now();
    for (const auto& [device, last_heartbeat] : writer.online_devices())
      live.seed(device, last_heartbeat, now);
    subscriber = std::make_unique<dds::DdsSubscriber>(
        config.dds, recorded_topics(),
        [this](const std::string& topic, const std::string& json) { on_sample(topic, json); });
    for (const auto& t : subscriber->refused_topics())
      log_line("not permitted to read " + t + " (permissions of " + config.dds.security_dir + ")");
    try {
      acknowledger = std::make_unique<dds::OutboxAcknowledger>(*subscriber);
    } catch (const std::exception& e) {
      // Recording still works; the robots keep every record until a service that may
      // acknowledge them takes it (docs/clinic.md).
      log_line(std::string("not permitted to publish ankle_rehab_OutboxAck (") + e.what() +
               "): the robots keep their records and send them again");
    }
    try {
      patients_publisher = std::make_unique<dds::ClinicPatientPublisher>(*subscriber);
      publish_clinic_patients("", 0);
    } catch (const std::exception& e) {
      log_line(std::string("the clinic's patients are not published (") + e.what() + ")");
    }
    writer_thread = std::thread([this] { run_writer(); });
  }

  /// The clinic patients named (all when origin_instance is empty) to every robot; the writer's
  /// connection, so on its thread (or before it starts).
  void publish_clinic_patients(const std::string& origin_instance, std::int64_t local_id) {
    if (!patients_publisher) return;
    for (const ClinicPatientRecord& p :
         read_clinic_patients(*connection, origin_instance, local_id)) {
      std::string record = p.record_json;
      try {
        record = with_history(*connection, p.pseudonym, p.record_json);
      } catch (const pqxx::broken_connection&) {
        throw;
      } catch (const std::exception& e) {
        // The patient goes without: each robot keeps the history it had.
        log_line("the history of clinic patient " + p.pseudonym + " not read: " + e.what());
      }
      if (!patients_publisher->publish(p.origin_instance, p.local_id, p.pseudonym, record))
        log_line("clinic patient " + p.pseudonym + " not published");
    }
  }

  /// After a patient change was merged: the merged patient to every robot.
  void publish_merged(const nlohmann::json& record) {
    try {
      const nlohmann::json change =
          nlohmann::json::parse(record.at("sample_json").get<std::string>());
      const nlohmann::json& id = change.at("clinic_id");
      publish_clinic_patients(id.at("origin_instance").get<std::string>(),
                              id.at("local_id").get<std::int64_t>());
    } catch (const std::exception& e) {
      // The next change of that patient, or the service's next start, publishes it.
      log_line(std::string("a merged clinic patient not published: ") + e.what());
    }
  }

  /// After a session's summary or an assessment was recorded: its patient, with the history
  /// it adds to, to every robot (docs/clinic.md, "History from every robot").
  void publish_history(const nlohmann::json& record) {
    if (!patients_publisher) return;
    try {
      const std::string pseudonym = history_pseudonym(record.value("topic", std::string()),
                                                      record.value("sample_json", std::string()));
      if (pseudonym.empty()) return;
      for (const auto& [origin, local_id] : clinic_ids_of(*connection, pseudonym))
        publish_clinic_patients(origin, local_id);
    } catch (const std::exception& e) {
      // The patient's next session or change, or the service's next start, publishes it.
      log_line(std::string("a clinic patient's history not published: ") + e.what());
    }
  }

  ~Impl() { stop_writer(); }

  static void migrate_logged(pqxx::connection& c) {
    const int was = migrate(c);
    if (was != schema_version())
      log_line("records database migrated from schema " + std::to_string(was) + " to " +
               std::to_string(schema_version()));
  }

  std::unique_ptr<pqxx::connection> connect() const {
    return std::make_unique<pqxx::connection>(config.database);
  }

  /// From DDS's threads: queue, never wait.
  void on_sample(const std::string& topic, const std::string& json) {
    if (!accepting) return;  // stopping: what is not taken now is sent again by its robot
    ++received;
    if (queue.try_push({topic, json})) {
      full_since_said = false;
      return;
    }
    ++refused;
    if (!full_since_said.exchange(true))
      log_line("the write queue is full (" + std::to_string(config.queue_capacity) +
               " samples): samples are refused until the database catches up");
  }

  void run_writer() {
    while (!stopping || queue.size() > 0) {
      for (QueuedSample& sample : queue.pop_some(kBatchLimit, std::chrono::milliseconds(100))) {
        if (stopping && drain_deadline_passed()) break;
        take(std::move(sample));
      }
      commit_batch();
      mark_silent_robots();
      // A batch of acknowledgements per robot, once the queue is drained, the batch is big or
      // the oldest has waited kAckDelay (a queue that never drains still acknowledges).
      if (queue.size() == 0 || pending_acks >= kAckBatch ||
          std::chrono::steady_clock::now() - last_acknowledged >= kAckDelay)
        acknowledge();
      if (stopping && drain_deadline_passed()) break;
    }
    acknowledge();
    write_last_heartbeats();
  }

  /// On the way out: each online robot's last heartbeat as it arrived (written at most every
  /// kWriteInterval), so that the next service times a robot that dies meanwhile from it.
  void write_last_heartbeats() {
    if (drain_deadline_passed()) return;
    for (const LiveStates::LastHeartbeat& r : live.unwritten())
      try {
        writer.write_last_heartbeat(r.device, r.last_heartbeat);
      } catch (const std::exception& e) {
        log_line(std::string("the robots' last heartbeats not written: ") + e.what());
        return;
      }
  }

  /// Publishes the acknowledgements of what is committed (or was already there).
  void acknowledge() {
    for (auto& [robot, seqs] : acks) {
      if (seqs.empty()) continue;
      if (!acknowledger) {
        seqs.clear();
        continue;
      }
      if (!acknowledger->acknowledge(robot.first, robot.second, seqs))
        log_line("an acknowledgement to " + robot.first + " not sent: it sends those again");
      acknowledged += seqs.size();
      seqs.clear();
    }
    pending_acks = 0;
    last_acknowledged = std::chrono::steady_clock::now();
  }

  [[nodiscard]] bool drain_deadline_passed() const {
    return std::chrono::steady_clock::now() >= drain_deadline.load();
  }

  /// Into the batch, or (a sample that RecordsWriter::writes_alone) written at once after it.
  void take(QueuedSample sample) {
    nlohmann::json parsed;
    try {
      parsed = nlohmann::json::parse(sample.json);
    } catch (const nlohmann::json::exception& e) {
      ++rejected;
      log_line("unreadable sample on " + sample.topic + ": " + e.what());
      return;
    }
    if (sample.topic == "ankle_rehab_Heartbeat") {
      take_heartbeat(std::move(sample), std::move(parsed));
    } else if (RecordsWriter::writes_alone(sample.topic, parsed)) {
      commit_batch();
      const auto began = std::chrono::steady_clock::now();
      const WriteResult result = write_retrying(sample.topic, parsed);
      if (result != WriteResult::unknown_device && result != WriteResult::ignored)
        transaction_times.add(std::chrono::steady_clock::now() - began, 1);
      written(sample, parsed, result);
      return;
    } else {
      batch.add(std::move(sample), std::move(parsed),
                [this](pqxx::work& w, const RecordBatch::Item& item) {
                  return writer.write(w, item.sample.topic, item.parsed);
                });
    }
    if (batch.size() >= kBatchLimit) commit_batch();
  }

  /// The batch in one transaction, then what its results ask for (acknowledgements above all).
  /// A batch the database refuses is written again a sample at a time: only the refused
  /// sample is lost (and not acknowledged: its robot sends it again).
  void commit_batch() {
    if (batch.empty()) return;
    bool together = true;
    const auto began = std::chrono::steady_clock::now();
    // `updated` once committed or refused; `ignored` when the service stopped first.
    const WriteResult outcome = retrying("a batch", nlohmann::json{{"samples", batch.size()}}, [&] {
      try {
        batch.write_together(*connection);
      } catch (const pqxx::broken_connection&) {
        throw;
      } catch (const pqxx::in_doubt_error&) {
        throw;
      } catch (const std::exception& e) {
        log_line("a batch of " + std::to_string(batch.size()) + " samples refused (" + e.what() +
                 "): written one at a time");
        together = false;
      }
      return WriteResult::updated;
    });
    if (together && outcome == WriteResult::updated)
      transaction_times.add(std::chrono::steady_clock::now() - began, batch.size());
    std::vector<RecordBatch::Item> items = batch.take();
    for (RecordBatch::Item& item : items) {
      if (!together) {
        const auto alone = std::chrono::steady_clock::now();
        item.result = retrying(item.sample.topic, item.parsed,
                               [&] { return RecordBatch::write_alone(*connection, item); });
        transaction_times.add(std::chrono::steady_clock::now() - alone, 1);
      }
      written(item.sample, item.parsed, item.result);
    }
  }

  /// After a sample's write: counted, acknowledged, held or releasing those held.
  void written(const QueuedSample& sample, const nlohmann::json& parsed, WriteResult result) {
    count(result);
    if (sample.topic == "ankle_rehab_OutboxRecord" &&
        (result == WriteResult::inserted || result == WriteResult::duplicate ||
         result == WriteResult::conflict || result == WriteResult::updated)) {
      acks[{parsed["device_id"].get<std::string>(), parsed["store_instance"].get<std::string>()}]
          .push_back(parsed["seq"].get<std::int64_t>());
      ++pending_acks;
    }
    if (sample.topic == "ankle_rehab_OutboxRecord" && result == WriteResult::inserted &&
        (parsed.value("topic", std::string()) == kPatientChangeTopic ||
         parsed.value("topic", std::string()) == kSamePersonTopic))
      publish_merged(parsed);
    if (sample.topic == "ankle_rehab_OutboxRecord" && result == WriteResult::inserted)
      publish_history(parsed);
    if (result == WriteResult::unknown_device) hold(sample, parsed);
    if (sample.topic == "ankle_rehab_DeviceIdentity2" && result == WriteResult::updated)
      release_held(parsed.value("device_id", std::string()));
  }

  /// A heartbeat of a robot not yet known is worth nothing later (the next one says the same,
  /// now): it is not held. Whether it is written is decided here, once: its write in the
  /// batch only writes.
  void take_heartbeat(QueuedSample sample, nlohmann::json parsed) {
    if (!parsed.is_object() || !parsed.contains("device_id")) return;  // a liveliness change
    const auto device = writer.devices().find(parsed.value("device_id", std::string()));
    if (device == writer.devices().end()) return;
    const std::int64_t row = device->second;
    if (!live.heartbeat(row, sample.received_at)) return;
    batch.add(std::move(sample), std::move(parsed),
              [this, row](pqxx::work& w, const RecordBatch::Item& item) {
                return writer.write_heartbeat(w, row, item.parsed.value("state", std::string()),
                                              item.sample.received_at);
              });
  }

  void mark_silent_robots() {
    const auto now = std::chrono::system_clock::now();
    if (now - last_silence_check < kSilenceCheckInterval) return;
    last_silence_check = now;
    for (const LiveStates::LastHeartbeat& s : live.gone_silent(now)) {
      retrying("offline", nlohmann::json{{"device", s.device}}, [&] {
        writer.mark_offline(s.device, s.last_heartbeat);
        return WriteResult::updated;
      });
      log_line("device row " + std::to_string(s.device) + " offline: no heartbeat for " +
               std::to_string(config.offline_after_ms) + " ms");
    }
  }

  /// Writes until it is written or refused: a lost connection is made again.
  WriteResult write_retrying(const std::string& topic, const nlohmann::json& sample) {
    return retrying(topic, sample, [&] { return writer.write(topic, sample); });
  }

  template <typename Write>
  WriteResult retrying(const std::string& topic, const nlohmann::json& sample, Write&& write_it) {
    auto backoff = std::chrono::milliseconds(100);
    for (;;) {
      try {
        return write_it();
      } catch (const pqxx::broken_connection& e) {
        log_line(std::string("database connection lost (") + e.what() + "): reconnecting");
      } catch (const pqxx::in_doubt_error& e) {
        log_line(std::string("commit in doubt (") + e.what() + "): writing again");
      } catch (const pqxx::sql_error& e) {
        ++rejected;
        log_line("the database refused a sample of " + topic + ": " + e.what() + " (" +
                 sample.dump() + ")");
        return WriteResult::ignored;
      } catch (const std::exception& e) {
        ++rejected;
        log_line("a sample of " + topic + " not written: " + e.what());
        return WriteResult::ignored;
      }
      reconnect(backoff);
      if (stopping && drain_deadline_passed()) return WriteResult::ignored;
    }
  }

  void reconnect(std::chrono::milliseconds& backoff) {
    for (;;) {
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, std::chrono::milliseconds(5000));
      try {
        auto fresh = connect();
        writer.prepare(*fresh);
        connection = std::move(fresh);
        ++reconnects;
        log_line("database connection made again");
        return;
      } catch (const std::exception& e) {
        log_line(std::string("database still unreachable: ") + e.what());
      }
      if (stopping && drain_deadline_passed()) return;
    }
  }

  void hold(const QueuedSample& sample, const nlohmann::json& parsed) {
    auto& list = held[parsed["device_id"].get<std::string>()];
    if (list.size() >= kHeldPerDevice) {
      list.erase(list.begin());
      --held_count;
      log_line("too many samples held for " + parsed["device_id"].get<std::string>() +
               " without its DeviceIdentity2: the oldest dropped");
    }
    list.push_back(sample);
    ++held_count;
  }

  void release_held(const std::string& device_id) {
    const auto it = held.find(device_id);
    if (it == held.end()) return;
    std::vector<QueuedSample> samples = std::move(it->second);
    held.erase(it);
    held_count -= samples.size();
    for (QueuedSample& s : samples)
      take(std::move(s));
  }

  void count(WriteResult r) {
    switch (r) {
      case WriteResult::inserted:
        ++inserted;
        break;
      case WriteResult::duplicate:
        ++duplicates;
        break;
      case WriteResult::conflict:
        ++conflicts;
        break;
      case WriteResult::updated:
        ++updated;
        break;
      case WriteResult::unknown_device:
      case WriteResult::ignored:
        break;
    }
  }

  void stop_writer() {
    accepting = false;  // nothing more is queued
    if (!stopping.exchange(true) &&
        drain_deadline.load() == std::chrono::steady_clock::time_point{})
      drain_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    if (writer_thread.joinable()) writer_thread.join();
    acknowledger.reset();  // it writes on the subscriber's participant
    subscriber.reset();
  }

  RecordsConfig config;
  SampleQueue queue;
  std::unique_ptr<pqxx::connection> connection;
  RecordsWriter writer;
  std::map<std::string, std::vector<QueuedSample>> held;
  LiveStates live;
  std::chrono::system_clock::time_point last_silence_check{};
  std::map<std::pair<std::string, std::string>, std::vector<std::int64_t>> acks;
  std::size_t pending_acks = 0;
  RecordBatch batch;  ///< the writer thread's, committed before anything else is written
  TransactionTimes transaction_times;
  std::chrono::steady_clock::time_point last_acknowledged = std::chrono::steady_clock::now();
  std::atomic<bool> accepting{true};
  std::atomic<bool> full_since_said{false};
  std::atomic<bool> stopping{false};
  std::atomic<std::chrono::steady_clock::time_point> drain_deadline{};
  std::atomic<std::uint64_t> received{0}, refused{0}, inserted{0}, duplicates{0}, conflicts{0},
      updated{0}, rejected{0}, reconnects{0}, held_count{0}, acknowledged{0};
  std::unique_ptr<dds::DdsSubscriber> subscriber;
  std::unique_ptr<dds::OutboxAcknowledger> acknowledger;
  std::unique_ptr<dds::ClinicPatientPublisher> patients_publisher;
  std::thread writer_thread;
};

RecordsService::RecordsService(const RecordsConfig& config)
    : impl_(std::make_unique<Impl>(config)) {}

RecordsService::~RecordsService() = default;

void RecordsService::stop(double drain_s) {
  impl_->accepting = false;
  impl_->drain_deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(drain_s));
  impl_->stop_writer();
}

ServiceStats RecordsService::stats() const {
  const Impl& i = *impl_;
  return {i.received, i.refused,  i.inserted,   i.duplicates, i.conflicts,
          i.updated,  i.rejected, i.reconnects, i.held_count, i.acknowledged};
}

std::string RecordsService::transaction_summary() const {
  return impl_->transaction_times.summary();
}

}  // namespace ankle::clinic
