// ankle-records-load: robots for the records service's scale benchmark (bench/records_scale.py,
// bench/README.md). Each robot is what ankled's DDS side is: the real publisher
// (ankle::dds::DdsPublisher, one participant per robot) with the real IDL mapping, fed the
// notifications a robot's session gives, and an outbox (here in memory instead of SQLite) that
// each record goes into before it is notified, as ankled's hub keeps it with the record
// (ankle::dds::clinic_record()), and the records service's acknowledgements empty. A robot runs
// sessions of --repetitions repetitions, one every 60 / --per-minute seconds, back to back: a
// SessionState at the start and at each repetition, a RepetitionReport stamped with the wall clock
// when it is handed over (its source timestamp, ended_unix_s), at the end a SessionState and a
// SessionSummary; the publisher adds the Heartbeat (2 Hz) and a DeviceState on each change of
// state, from the telemetry fed at --telemetry-hz. At the end it waits (bounded) for every outbox
// to empty and prints one JSON line: each robot's device id, store instance, sessions and
// repetitions sent and what stayed unacknowledged, and what its outbox resent (by topic; the
// reports by key).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "CLI/CLI.hpp"
#include "ankle/dds/dds.hpp"

namespace {

using ankle::control::SessionState;
namespace session = ankle::session;

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The robot's outbox as the store keeps it (sequence numbers that only grow), in memory.
class MemoryOutbox final : public ankle::dds::Outbox {
 public:
  std::int64_t append(const std::string& topic, const std::string& sample_json) {
    const std::lock_guard lock(mutex_);
    const std::int64_t seq = ++last_;
    entries_[seq] = {seq, topic, sample_json};
    return seq;
  }
  std::int64_t newest() override {
    const std::lock_guard lock(mutex_);
    return entries_.empty() ? 0 : entries_.rbegin()->first;
  }
  std::vector<Entry> pending(std::int64_t after, int limit) override {
    const std::lock_guard lock(mutex_);
    std::vector<Entry> out;
    for (auto it = entries_.upper_bound(after); it != entries_.end() && limit-- > 0; ++it)
      out.push_back(it->second);
    return out;
  }
  void acknowledge(const std::vector<std::int64_t>& seqs) override {
    const std::lock_guard lock(mutex_);
    for (const std::int64_t seq : seqs)
      entries_.erase(seq);
  }
  /// Counted by topic; a RepetitionReport's key kept, so that records_scale.py tells the lag
  /// of reports sent once from that of reports resent.
  void resent(std::int64_t seq) override {
    const std::lock_guard lock(mutex_);
    ++resends_;
    const auto it = entries_.find(seq);
    if (it == entries_.end()) return;  // acknowledged meanwhile
    ++resends_by_topic_[it->second.topic];
    if (it->second.topic != "ankle_rehab_RepetitionReport") return;
    const auto sample = nlohmann::json::parse(it->second.sample_json, nullptr, false);
    if (sample.is_object())
      resent_repetitions_.insert(
          {sample.value("session_id", std::int64_t{0}), sample.value("index", std::int64_t{0})});
  }
  /// {"resends": n, "by_topic": {...}, "repetitions": [[session_id, index], ...]}
  nlohmann::json resends() {
    const std::lock_guard lock(mutex_);
    nlohmann::json reps = nlohmann::json::array();
    for (const auto& [session, index] : resent_repetitions_)
      reps.push_back({session, index});
    return {{"resends", resends_}, {"by_topic", resends_by_topic_}, {"repetitions", reps}};
  }
  /// A load generator's robots keep no patients: the clinic's are not theirs to import.
  void import_clinic_patient(const std::string& /*origin_instance*/, std::int64_t /*local_id*/,
                             const std::string& /*record_json*/) override {}
  std::size_t size() {
    const std::lock_guard lock(mutex_);
    return entries_.size();
  }
  /// What stayed: "seq topic" each.
  std::vector<std::string> left() {
    const std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (const auto& [seq, e] : entries_)
      out.push_back(std::to_string(seq) + " " + e.topic);
    return out;
  }

 private:
  std::mutex mutex_;
  std::int64_t last_ = 0;
  std::map<std::int64_t, Entry> entries_;
  std::uint64_t resends_ = 0;
  std::map<std::string, std::uint64_t> resends_by_topic_;
  std::set<std::pair<std::int64_t, std::int64_t>> resent_repetitions_;
};

std::string random_uuid(std::mt19937_64& random) {
  const std::uint64_t high = random(), low = random();
  char text[37];
  std::snprintf(text, sizeof text, "%08x-%04x-4%03x-%04x-%012llx",
                static_cast<unsigned>(high >> 32), static_cast<unsigned>((high >> 16) & 0xffff),
                static_cast<unsigned>(high & 0x0fff),
                static_cast<unsigned>(0x8000 | ((low >> 48) & 0x3fff)),
                static_cast<unsigned long long>(low & 0xffffffffffffULL));
  return text;
}

struct Robot {
  std::string device_id, store_instance;
  MemoryOutbox outbox;
  std::unique_ptr<ankle::dds::DdsPublisher> publisher;
  session::SessionContext context;
  SessionState state = SessionState::ready;
  int repetition = 0;  ///< finished in the running session
  double next_at = 0.0;
  int sessions = 0, repetitions = 0;
};

/// A record as ankled's hub hands it on: into the outbox, then to the publisher.
void notify_record(Robot& r, const session::Notification& n) {
  if (const auto record = ankle::dds::clinic_record(n, r.device_id, unix_now_s()))
    (void)r.outbox.append(record->topic, record->sample_json);
  r.publisher->notify(n);
}

void telemetry(Robot& r, double now) {
  session::TelemetryNotice t;
  t.sample.session_id = static_cast<std::uint64_t>(r.context.id);
  t.sample.state = r.state;
  t.sample.repetition = r.state == SessionState::running ? r.repetition : -1;
  t.sample_unix_s = now;
  r.publisher->notify(t);
}

void session_state(Robot& r, int cycles, double now) {
  notify_record(r,
                session::SessionStateNotice{r.context.id, r.context.patient_pseudonym, r.state,
                                            r.repetition, cycles, now - r.context.started_unix_s});
}

/// The robot's next event: a session's start, a repetition, the end after the last.
void step(Robot& r, int repetitions, double period_s, double now) {
  if (r.state != SessionState::running) {
    ++r.sessions;
    r.context = {r.sessions, "P-" + r.device_id + "-" + std::to_string(r.sessions % 5), "bench",
                 now};
    r.state = SessionState::running;
    r.repetition = 0;
    session_state(r, repetitions, now);
    r.next_at = now + period_s;
    return;
  }
  session::RepetitionNotice n;
  n.session = r.context;
  n.repetition.report.index = r.repetition;
  n.repetition.report.rom_positive_deg = 20.0 + r.repetition * 0.1;
  n.repetition.report.rom_negative_deg = 15.0 + r.repetition * 0.1;
  n.repetition.report.peak_force_n = 110.0;
  n.repetition.report.constant_speed_fraction = 0.5;
  n.repetition.report.sparc = {-2.4, -2.5};
  n.repetition.report.ldlj = {-6.1, -6.3};
  n.repetition.report.t_start_s = now - period_s - r.context.started_unix_s;
  n.repetition.report.t_end_s = now - r.context.started_unix_s;
  n.repetition.ended_unix_s = unix_now_s();  // the source timestamp the lag is measured from
  notify_record(r, n);
  ++r.repetition;
  ++r.repetitions;
  session_state(r, repetitions, now);
  r.next_at = now + period_s;
  if (r.repetition < repetitions) return;
  r.state = SessionState::completed;
  session_state(r, repetitions, now);
  session::SummaryNotice s;
  s.session = r.context;
  s.summary.repetitions = repetitions;
  s.summary.duration_s = now - r.context.started_unix_s;
  s.summary.planned_duration_s = repetitions * period_s;
  s.summary.rom_positive_deg = 21.0;
  s.summary.rom_negative_deg = 16.0;
  s.summary.peak_force_n = 110.0;
  s.summary.mean_constant_speed_fraction = 0.5;
  s.summary.mean_sparc = -2.45;
  s.ended_unix_s = unix_now_s();
  notify_record(r, s);
  r.next_at = now;  // the next session at once: the robot's rate stays `per_minute`
}

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ankle-records-load: robots publishing their sessions for ankle-records");
  int robots = 10, first = 1, domain = 0, repetitions = 10;
  double seconds = 180.0, per_minute = 10.0, telemetry_hz = 10.0, drain_s = 30.0, linger_s = 0.0;
  std::string prefix = "bench";
  app.add_option("--robots", robots, "robots in this process")->check(CLI::Range(1, 100));
  app.add_option("--first", first, "the first robot's number (device ids PREFIX-NNN)");
  app.add_option("--prefix", prefix, "device id prefix");
  app.add_option("--dds-domain", domain)->check(CLI::Range(0, 232));
  app.add_option("--seconds", seconds, "sessions are started and run for this long");
  app.add_option("--per-minute", per_minute, "repetitions a minute per robot");
  app.add_option("--repetitions", repetitions, "repetitions per session");
  app.add_option("--telemetry-hz", telemetry_hz, "telemetry notifications a second per robot");
  app.add_option("--drain", drain_s, "at most this long for the outboxes to empty at the end");
  app.add_option("--linger", linger_s,
                 "then stay this long, resending what is due (tests/clinic/test_resend.py)");
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  ankle::dds::DdsOptions options;
  options.domain_id = domain;
  std::mt19937_64 random(std::random_device{}());
  std::vector<std::unique_ptr<Robot>> fleet;
  for (int i = 0; i < robots; ++i) {
    auto r = std::make_unique<Robot>();
    char id[64];
    std::snprintf(id, sizeof id, "%s-%03d", prefix.c_str(), first + i);
    r->device_id = id;
    r->store_instance = random_uuid(random);
    ankle::dds::DeviceIdentity identity;
    identity.device_id = r->device_id;
    identity.software_version = "bench";
    identity.store_instance = r->store_instance;
    r->publisher = std::make_unique<ankle::dds::DdsPublisher>(options, identity, &r->outbox);
    fleet.push_back(std::move(r));
  }
  const double period_s = 60.0 / per_minute;
  const double start = unix_now_s();
  // Spread over one repetition's period, as robots of a ward are not in step.
  for (std::size_t i = 0; i < fleet.size(); ++i)
    fleet[i]->next_at = start + period_s * static_cast<double>(i) / static_cast<double>(robots);
  const double tick_s = 1.0 / telemetry_hz;
  for (double now = start; now < start + seconds && !g_stop; now = unix_now_s()) {
    for (auto& r : fleet) {
      if (now >= r->next_at) step(*r, repetitions, period_s, now);
      telemetry(*r, now);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(tick_s));
  }
  // A session under way at the end is left open, as a robot's would be: its repetitions
  // count, it has no summary.
  const double drain_until = unix_now_s() + drain_s;
  const auto outstanding = [&] {
    std::size_t n = 0;
    for (auto& r : fleet)
      n += r->outbox.size();
    return n;
  };
  while (outstanding() > 0 && unix_now_s() < drain_until)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (const double until = unix_now_s() + linger_s; unix_now_s() < until && !g_stop;)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  nlohmann::json out = {{"robots", nlohmann::json::array()},
                        {"unacknowledged", outstanding()},
                        {"drain_s", unix_now_s() - (drain_until - drain_s)}};
  for (auto& r : fleet) {
    const ankle::dds::PublisherStats s = r->publisher->stats();
    out["robots"].push_back(
        {{"device_id", r->device_id},
         {"store_instance", r->store_instance},
         {"sessions_started", r->sessions},
         {"sessions_completed", r->sessions - (r->state == SessionState::running ? 1 : 0)},
         {"repetitions", r->repetitions},
         {"outbox_resent", s.outbox_resent},
         {"resent", r->outbox.resends()},
         {"unacknowledged", r->outbox.left()},
         {"write_errors", s.write_errors},
         {"outbox_errors", s.outbox_errors}});
  }
  std::cout << out.dump() << std::endl;
  return 0;
}
