#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <map>
#include <mutex>
#include <thread>
#include <type_traits>
#include <variant>

#include "ankle/dds/dds.hpp"
#include "ankle_rehab.h"
#include "clinic_link.hpp"
#include "idl_mapping.hpp"
#include "outbox_link.hpp"
#include "participant.hpp"
#include "record_samples.hpp"

namespace ankle::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

constexpr std::size_t kQueueLimit = 4096;
constexpr std::size_t kBatchSamples = 10;  // at the hub's 100 Hz: 10 batches a second
constexpr double kBatchMaxAgeS = 0.2;
constexpr double kHeartbeatPeriodS = 0.5;
constexpr std::size_t kSessionsKept = 8;  // sessions whose reports late joiners still get

}  // namespace

struct DdsPublisher::Impl {
  Impl(const DdsOptions& options, DeviceIdentity id, Outbox* outbox)
      : identity(std::move(id)), participant(options, "ankled " + identity.device_id) {
    publisher = participant.get().create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    if (publisher == nullptr) throw std::runtime_error("DDS publisher could not be created");
    for (const std::string& name : topic_names()) {
      // The records service's: the robot reads them.
      if (name == "ankle_rehab_OutboxAck" || name == "ankle_rehab_ClinicPatient") continue;
      fdds::DataWriter* w =
          publisher->create_datawriter_with_profile(&participant.topic(name), name);
      if (w == nullptr && !options.security_dir.empty())
        throw std::runtime_error("the DDS permissions of '" + options.security_dir +
                                 "' do not let this participant publish " + name +
                                 " (is it the device's directory?)");
      if (w == nullptr)
        throw std::runtime_error("DDS data_writer profile '" + name +
                                 "' is missing from the profile file, or invalid");
      writers[name] = w;
    }
    if (outbox != nullptr && !identity.store_instance.empty()) {
      outbox_link =
          std::make_unique<OutboxLink>(participant, *writers.at("ankle_rehab_OutboxRecord"),
                                       *outbox, identity, !options.security_dir.empty());
      clinic_link =
          std::make_unique<ClinicLink>(participant, *outbox, !options.security_dir.empty());
    }
    started_unix_s = unix_now_s();
    // DeviceIdentity2 is DeviceIdentity and the store instance, beside it while subscribers
    // built from the older IDL remain (docs/dds.md, "How the types evolve").
    const auto identify = [this](auto& sample) {
      sample.device_id(identity.device_id);
      sample.model(identity.model);
      sample.software_version(identity.software_version);
      sample.mode(identity.mode);
      sample.can_interface(identity.can_interface);
      sample.started_unix_s(started_unix_s);
    };
    ankle_rehab::DeviceIdentity identity_sample;
    identify(identity_sample);
    write("ankle_rehab_DeviceIdentity", identity_sample);
    ankle_rehab::DeviceIdentity2 identity2;
    identify(identity2);
    identity2.store_instance(identity.store_instance);
    write("ankle_rehab_DeviceIdentity2", identity2);
    thread = std::thread([this] {
      (void)pthread_setname_np(pthread_self(), "ankled-dds");
      run();
    });
  }

  ~Impl() {
    {
      const std::lock_guard lock(mutex);
      stopping = true;
    }
    wake.notify_all();
    if (thread.joinable()) thread.join();
  }

  template <class T>
  void write(const std::string& topic, T& sample) {
    if (writers.at(topic)->write(&sample)) {
      ++written;
    } else {
      ++errors;
    }
  }

  void run() {
    std::deque<session::Notification> work;
    double last_heartbeat = 0.0;
    for (;;) {
      {
        std::unique_lock lock(mutex);
        wake.wait_for(lock, std::chrono::milliseconds(50),
                      [this] { return stopping || !queue.empty(); });
        if (stopping && queue.empty()) break;
        work.swap(queue);
      }
      for (const session::Notification& n : work) {
        try {
          handle(n);
        } catch (const std::exception&) {
          ++errors;  // a sample DDS refuses (e.g. a batch over its bound) is counted, never fatal
        }
      }
      const double now = unix_now_s();
      if (!batch.samples().empty() && now - batch_started_unix_s >= kBatchMaxAgeS) write_batch();
      if (now - last_heartbeat >= kHeartbeatPeriodS) {
        last_heartbeat = now;
        heartbeat(now);
      }
      if (outbox_link) {
        // The records of what was just handled are in the outbox already (the hub keeps each
        // with the record itself, before it notifies): they go out now, after their topics.
        outbox_link->publish_new();
        outbox_link->resend_due();
      }
      {
        const std::lock_guard lock(mutex);
        processed += work.size();
      }
      work.clear();
      drained.notify_all();
    }
    if (!batch.samples().empty()) write_batch();
  }

  /// Maps one notification to its topics' samples (idl_mapping.hpp) and writes them; an
  /// assessment's single direction and an active session's single result are not DDS topics
  /// (their Assessment and StrengthReport come at the end).
  void handle(const session::Notification& n) {
    const double now = unix_now_s();
    if (const auto* t = std::get_if<session::TelemetryNotice>(&n)) return on_telemetry(*t, now);
    (void)for_record(n, identity.device_id, now, [this](const char* topic, auto& sample) {
      if constexpr (!std::is_same_v<std::remove_cvref_t<decltype(sample)>,
                                    ankle_rehab::SafetyEvent>)
        track_session(sample.session_id());
      write(topic, sample);
    });
  }

  void on_telemetry(const session::TelemetryNotice& t, double now) {
    const auto session = static_cast<std::int64_t>(t.sample.session_id);
    const std::string state(control::to_string(t.sample.state));
    if (!batch.samples().empty() && (session != batch.session_id() || state != batch.state()))
      write_batch();
    if (batch.samples().empty()) {
      batch.session_id(session);
      batch.state(state);
      batch_started_unix_s = now;
    }
    batch.samples().push_back(telemetry_sample(t));
    last_telemetry_unix_s = now;
    if (batch.samples().size() >= kBatchSamples) write_batch();

    ankle_rehab::DeviceState d = device_state(t, identity.device_id, now);
    if (!have_device_state || device_state_changed(d, last_device_state)) {
      last_device_state = d;
      have_device_state = true;
      write("ankle_rehab_DeviceState", d);
    }
  }

  void write_batch() {
    batch.device_id(identity.device_id);
    batch.batch_seq(++batch_seq);
    write("ankle_rehab_Telemetry", batch);
    batch.samples().clear();
  }

  void heartbeat(double now) {
    ankle_rehab::Heartbeat h;
    h.device_id(identity.device_id);
    h.seq(++heartbeat_seq);
    h.uptime_s(now - started_unix_s);
    h.state(have_device_state ? last_device_state.state() : std::string("starting"));
    h.loop_live(last_telemetry_unix_s > 0.0 && now - last_telemetry_unix_s < 0.5);
    write("ankle_rehab_Heartbeat", h);
  }

  /// Keeps the reports of the last kSessionsKept sessions for late joiners; older instances
  /// are unregistered so that a daemon running for months does not grow its histories.
  void track_session(std::int64_t session) {
    if (std::find(sessions.begin(), sessions.end(), session) != sessions.end()) return;
    sessions.push_back(session);
    if (sessions.size() <= kSessionsKept) return;
    const std::int64_t old = sessions.front();
    sessions.pop_front();
    // Each per-session topic's instance of that session (keyed by device and session).
    const auto unregister = [&]<class T>(const char* topic, T key) {
      key.device_id(identity.device_id);
      key.session_id(old);
      (void)writers.at(topic)->unregister_instance(&key, fdds::HANDLE_NIL);
    };
    unregister("ankle_rehab_SessionState", ankle_rehab::SessionState{});
    unregister("ankle_rehab_RepetitionReport", ankle_rehab::RepetitionReport{});
    unregister("ankle_rehab_SessionSummary", ankle_rehab::SessionSummary{});
    unregister("ankle_rehab_Assessment", ankle_rehab::Assessment{});
    unregister("ankle_rehab_StrengthReport", ankle_rehab::StrengthReport{});
  }

  DeviceIdentity identity;
  Participant participant;
  fdds::Publisher* publisher = nullptr;
  std::map<std::string, fdds::DataWriter*> writers;
  double started_unix_s = 0.0;

  std::mutex mutex;  // queue, counters, stopping
  std::condition_variable wake, drained;
  std::deque<session::Notification> queue;
  std::uint64_t enqueued = 0, processed = 0, dropped = 0;
  bool stopping = false;
  std::thread thread;

  // The publishing thread's own state.
  ankle_rehab::Telemetry batch;
  double batch_started_unix_s = 0.0, last_telemetry_unix_s = 0.0;
  std::uint64_t batch_seq = 0, heartbeat_seq = 0;
  ankle_rehab::DeviceState last_device_state;  ///< the last one written
  bool have_device_state = false;
  std::deque<std::int64_t> sessions;
  std::atomic<std::uint64_t> written{0}, errors{0};
  std::unique_ptr<OutboxLink> outbox_link;  ///< with a store only; its reader goes first
  std::unique_ptr<ClinicLink> clinic_link;  ///< with a store only
};

DdsPublisher::DdsPublisher(const DdsOptions& options, DeviceIdentity identity, Outbox* outbox)
    : impl_(std::make_unique<Impl>(options, std::move(identity), outbox)) {}

DdsPublisher::~DdsPublisher() = default;

void DdsPublisher::notify(const session::Notification& notification) {
  const auto is_telemetry = [](const session::Notification& n) {
    return std::holds_alternative<session::TelemetryNotice>(n);
  };
  {
    const std::lock_guard lock(impl_->mutex);
    if (impl_->queue.size() >= kQueueLimit) {
      // Full: telemetry goes first; session and safety notifications are never dropped.
      if (is_telemetry(notification)) {
        ++impl_->dropped;
        return;
      }
      const auto it = std::find_if(impl_->queue.begin(), impl_->queue.end(), is_telemetry);
      if (it != impl_->queue.end()) {
        impl_->queue.erase(it);
        ++impl_->dropped;
        ++impl_->processed;  // it will never be processed; keep flush()'s count right
      }
    }
    impl_->queue.push_back(notification);
    ++impl_->enqueued;
  }
  impl_->wake.notify_one();
}

void DdsPublisher::flush(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  {
    std::unique_lock lock(impl_->mutex);
    const std::uint64_t target = impl_->enqueued;
    impl_->wake.notify_one();
    impl_->drained.wait_until(lock, deadline, [&] { return impl_->processed >= target; });
  }
  for (auto& [name, writer] : impl_->writers) {
    if (name == "ankle_rehab_Telemetry") continue;  // best effort: nothing to acknowledge
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    (void)writer->wait_for_acknowledgments(
        eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(left.count() / 1'000'000'000),
                                       static_cast<std::uint32_t>(left.count() % 1'000'000'000)));
  }
}

PublisherStats DdsPublisher::stats() const {
  PublisherStats s;
  s.samples_written = impl_->written.load();
  s.write_errors = impl_->errors.load();
  if (impl_->outbox_link) {
    s.outbox_resent = impl_->outbox_link->resent.load();
    s.outbox_acknowledged = impl_->outbox_link->acknowledged.load();
    s.outbox_errors = impl_->outbox_link->errors.load();
  }
  const std::lock_guard lock(impl_->mutex);
  s.notifications_dropped = impl_->dropped;
  return s;
}

}  // namespace ankle::dds
