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

#include "ankle/dds/dds.hpp"
#include "codec.hpp"
#include "participant.hpp"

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
  Impl(const DdsOptions& options, DeviceIdentity id)
      : identity(std::move(id)), participant(options, "ankled " + identity.device_id) {
    publisher = participant.get().create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    if (publisher == nullptr) throw std::runtime_error("DDS publisher could not be created");
    for (const std::string& name : topic_names()) {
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
    started_unix_s = unix_now_s();
    ankle_rehab::DeviceIdentity identity_sample;
    identity_sample.device_id(identity.device_id);
    identity_sample.model(identity.model);
    identity_sample.software_version(identity.software_version);
    identity_sample.mode(identity.mode);
    identity_sample.can_interface(identity.can_interface);
    identity_sample.started_unix_s(started_unix_s);
    write("ankle_rehab_DeviceIdentity", identity_sample);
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
    std::deque<std::pair<std::string, nlohmann::json>> work;
    double last_heartbeat = 0.0;
    for (;;) {
      {
        std::unique_lock lock(mutex);
        wake.wait_for(lock, std::chrono::milliseconds(50),
                      [this] { return stopping || !queue.empty(); });
        if (stopping && queue.empty()) break;
        work.swap(queue);
      }
      for (const auto& [topic, params] : work) {
        try {
          handle(topic, params);
        } catch (const std::exception&) {
          ++errors;  // a malformed notification is counted, never fatal
        }
      }
      const double now = unix_now_s();
      if (!batch.samples().empty() && now - batch_started_unix_s >= kBatchMaxAgeS) write_batch();
      if (now - last_heartbeat >= kHeartbeatPeriodS) {
        last_heartbeat = now;
        heartbeat(now);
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

  void handle(const std::string& topic, const nlohmann::json& j) {
    if (topic == "telemetry") return on_telemetry(j);
    if (topic == "safety") return on_safety(j);
    if (topic != "session") return;
    const std::string event = j.value("event", "");
    const std::int64_t session = j.at("id").get<std::int64_t>();
    track_session(session);
    const std::string pseudonym = j.value("patient_pseudonym", "");
    if (event == "state") {
      ankle_rehab::SessionState s;
      s.device_id(identity.device_id);
      s.session_id(session);
      s.patient_pseudonym(pseudonym);
      s.stamp_unix_s(unix_now_s());
      s.state(j.at("state").get<std::string>());
      const auto& progress = j.at("progress");
      s.cycle(progress.value("cycle", 0));
      s.cycles(progress.value("cycles", 0));
      s.elapsed_s(progress.value("elapsed_s", 0.0));
      write("ankle_rehab_SessionState", s);
    } else if (event == "repetition") {
      ankle_rehab::RepetitionReport r;
      const auto& rep = j.at("repetition");
      from_json(rep, r);
      from_json(j.at("plan"), r);  // profile, motion, amplitudes, top speed
      r.device_id(identity.device_id);
      r.session_id(session);
      r.patient_pseudonym(pseudonym);
      r.started_by(j.value("started_by", ""));
      r.session_started_unix_s(j.value("started_unix_s", 0.0));
      r.duration_s(rep.value("t_end_s", 0.0) - rep.value("t_start_s", 0.0));
      write("ankle_rehab_RepetitionReport", r);
    } else if (event == "summary") {
      ankle_rehab::SessionSummary s;
      from_json(j.at("summary"), s);
      s.device_id(identity.device_id);
      s.session_id(session);
      s.patient_pseudonym(pseudonym);
      write("ankle_rehab_SessionSummary", s);
    } else if (event == "assessment") {
      ankle_rehab::Assessment a;
      from_json(j.at("assessment"), a);  // outcome, motion, threshold, speed, directions
      a.device_id(identity.device_id);
      a.session_id(session);
      a.patient_pseudonym(pseudonym);
      a.started_unix_s(j.value("started_unix_s", 0.0));
      a.ended_unix_s(j.value("ended_unix_s", 0.0));
      a.started_by(j.value("started_by", ""));
      write("ankle_rehab_Assessment", a);
    }
  }

  void on_telemetry(const nlohmann::json& j) {
    const std::int64_t session = j.value("session_id", std::int64_t{0});
    const std::string state = j.value("state", "");
    if (!batch.samples().empty() && (session != batch.session_id() || state != batch.state()))
      write_batch();
    if (batch.samples().empty()) {
      batch.session_id(session);
      batch.state(state);
      batch_started_unix_s = unix_now_s();
    }
    batch.samples().emplace_back();
    from_json(j, batch.samples().back());
    last_telemetry_unix_s = unix_now_s();
    if (batch.samples().size() >= kBatchSamples) write_batch();

    ankle_rehab::DeviceState d;
    d.device_id(identity.device_id);
    d.state(state);
    d.latched(j.value("latched", false));
    d.faults(j.value("faults", std::vector<std::string>{}));
    d.strap_closed(j.value("strap_closed", false));
    d.buckle_powered(j.value("buckle_powered", false));
    decode(j.at("measured_pose_deg"), d.pose_deg());
    const bool changed = !have_device_state || d.state() != device_state.state() ||
                         d.latched() != device_state.latched() ||
                         d.faults() != device_state.faults() ||
                         d.strap_closed() != device_state.strap_closed() ||
                         d.buckle_powered() != device_state.buckle_powered();
    if (changed) {
      d.stamp_unix_s(unix_now_s());
      device_state = d;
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

  void on_safety(const nlohmann::json& j) {
    ankle_rehab::SafetyEvent e;
    from_json(j, e);
    e.device_id(identity.device_id);
    e.stamp_unix_s(unix_now_s());
    write("ankle_rehab_SafetyEvent", e);
  }

  void heartbeat(double now) {
    ankle_rehab::Heartbeat h;
    h.device_id(identity.device_id);
    h.seq(++heartbeat_seq);
    h.uptime_s(now - started_unix_s);
    h.state(have_device_state ? device_state.state() : std::string("starting"));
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
    ankle_rehab::SessionState s;
    s.device_id(identity.device_id);
    s.session_id(old);
    (void)writers.at("ankle_rehab_SessionState")->unregister_instance(&s, fdds::HANDLE_NIL);
    ankle_rehab::RepetitionReport r;
    r.device_id(identity.device_id);
    r.session_id(old);
    (void)writers.at("ankle_rehab_RepetitionReport")->unregister_instance(&r, fdds::HANDLE_NIL);
    ankle_rehab::SessionSummary m;
    m.device_id(identity.device_id);
    m.session_id(old);
    (void)writers.at("ankle_rehab_SessionSummary")->unregister_instance(&m, fdds::HANDLE_NIL);
    ankle_rehab::Assessment as;
    as.device_id(identity.device_id);
    as.session_id(old);
    (void)writers.at("ankle_rehab_Assessment")->unregister_instance(&as, fdds::HANDLE_NIL);
  }

  DeviceIdentity identity;
  Participant participant;
  fdds::Publisher* publisher = nullptr;
  std::map<std::string, fdds::DataWriter*> writers;
  double started_unix_s = 0.0;

  std::mutex mutex;  // queue, counters, stopping
  std::condition_variable wake, drained;
  std::deque<std::pair<std::string, nlohmann::json>> queue;
  std::uint64_t enqueued = 0, processed = 0, dropped = 0;
  bool stopping = false;
  std::thread thread;

  // The publishing thread's own state.
  ankle_rehab::Telemetry batch;
  double batch_started_unix_s = 0.0, last_telemetry_unix_s = 0.0;
  std::uint64_t batch_seq = 0, heartbeat_seq = 0;
  ankle_rehab::DeviceState device_state;
  bool have_device_state = false;
  std::deque<std::int64_t> sessions;
  std::atomic<std::uint64_t> written{0}, errors{0};
};

DdsPublisher::DdsPublisher(const DdsOptions& options, DeviceIdentity identity)
    : impl_(std::make_unique<Impl>(options, std::move(identity))) {}

DdsPublisher::~DdsPublisher() = default;

void DdsPublisher::notify(const std::string& topic, const nlohmann::json& params) {
  {
    const std::lock_guard lock(impl_->mutex);
    if (impl_->queue.size() >= kQueueLimit) {
      // Full: telemetry goes first; session and safety notifications are never dropped.
      if (topic == "telemetry") {
        ++impl_->dropped;
        return;
      }
      const auto it = std::find_if(impl_->queue.begin(), impl_->queue.end(),
                                   [](const auto& q) { return q.first == "telemetry"; });
      if (it != impl_->queue.end()) {
        impl_->queue.erase(it);
        ++impl_->dropped;
        ++impl_->processed;  // it will never be processed; keep flush()'s count right
      }
    }
    impl_->queue.emplace_back(topic, params);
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
  const std::lock_guard lock(impl_->mutex);
  s.notifications_dropped = impl_->dropped;
  return s;
}

}  // namespace ankle::dds
