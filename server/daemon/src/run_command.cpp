#include "run_command.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <thread>

#include <pwd.h>
#include <unistd.h>

#include "ankle/cli/args.hpp"
#include "ankle/config/geometry_toml.hpp"
#include "ankle/control/control_loop.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/motion_series.hpp"
#include "ankle/core/units.hpp"
#include "ankle/daemon/device_stack.hpp"
#include "ankle/json/control_json.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/session/ring_reader.hpp"
#include "ankle/session/session_recorder.hpp"
#include "ankle/session/telemetry_csv.hpp"
#include "dds_setup.hpp"

namespace ankle::daemon {
namespace {

using control::SessionState;

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The user running the command: who "started" the session in its DDS reports.
std::string login_name() {
  if (const passwd* pw = getpwuid(geteuid()); pw != nullptr && pw->pw_name != nullptr)
    return pw->pw_name;
  return "";
}

/// What the consumer side of the rings keeps of a session: everything `ankled run` reports.
class Collector {
 public:
  /// `notify` (may be empty) gets the notifications the daemon's hub would publish: the same
  /// topics and JSON, so DDS carries the same samples as from the server.
  using Notify = std::function<void(const std::string& topic, const nlohmann::json& params)>;
  Collector(const core::Plan& plan, const core::Kinematics& kinematics, double rate_hz,
            std::string patient_pseudonym, Notify notify)
      : recorder_(plan, kinematics, rate_hz),
        plan_(plan),
        axis_(static_cast<std::size_t>(plan.axis())),
        notify_(std::move(notify)) {
    session_.id = kSessionId;
    session_.patient_pseudonym = std::move(patient_pseudonym);
    session_.started_by = login_name();
  }

  /// Reads the rings as the daemon's hub does (session::drain_rings: events, then samples);
  /// `loop_now_s` is the loop's time now, so that a sample carries its own wall-clock time.
  void drain(control::SessionEngine& engine, double loop_now_s) {
    const double wall_now_s = unix_now_s();
    session::drain_rings(
        engine, [&](const control::LoopEvent& e) { on_event(e); },
        [&](const control::TelemetrySample& s) {
          on_sample(s, session::unix_at(s.t_s, loop_now_s, wall_now_s));
        });
  }

  /// The safety events from the session's start on (not the start-up latch before it).
  [[nodiscard]] std::vector<safety::SafetyEvent> session_events() const {
    std::vector<safety::SafetyEvent> out;
    for (const auto& e : safety_)
      if (start_t_s_ >= 0.0 && e.t_s >= start_t_s_) out.push_back(e);
    return out;
  }

  /// The session's summary notification, once it has ended.
  void finish() {
    if (!notify_ || start_t_s_ < 0.0) return;
    notify_("session",
            json::summary_event(
                session_, json::session_summary(control::to_string(state_), plan_,
                                                recorder_.repetitions(), last_t_s_ - start_t_s_,
                                                static_cast<int>(session_events().size()), session_,
                                                unix_now_s())));
  }

  static constexpr std::uint64_t kSessionId = 1;
  SessionState state_ = SessionState::idle;
  session::SessionRecorder recorder_;
  std::vector<session::CsvRow> rows_;
  std::vector<safety::SafetyEvent> safety_;
  std::vector<std::string> rejections_;

 private:
  void on_sample(const control::TelemetrySample& s, double sample_unix_s) {
    state_ = s.state;
    if (s.session_id != kSessionId) return;
    if (s.state == SessionState::running && !recording_ && start_t_s_ < 0.0) {
      recording_ = true;
      start_t_s_ = s.t_s;
      session_.started_unix_s = sample_unix_s;
    }
    if (recording_) {
      if (recorder_.add(s) && notify_) {
        const session::RepetitionReport& r = recorder_.last_repetition();
        // Stamped with its end, as the daemon does.
        notify_("session",
                json::repetition_event(
                    session_, plan_.spec(),
                    json::repetition(r, session::unix_at(r.t_end_s, s.t_s, sample_unix_s))));
      }
      rows_.push_back({s.t_s, s.measured_pose_rad[axis_], s.actual_displacement_m, s.force_n,
                       std::string(control::to_string(s.state))});
    }
    if (control::is_terminal(s.state)) recording_ = false;
    if (notify_) publish(s, sample_unix_s);
  }
  void on_event(const control::LoopEvent& e) {
    if (e.kind == control::EventKind::safety) {
      safety_.push_back(e.safety);
      if (notify_) notify_("safety", session::safety_notification(e.safety, e.session_id));
    } else if (e.kind == control::EventKind::command_ack &&
               e.rejection != control::Rejection::none) {
      rejections_.push_back(std::string(control::to_string(e.command)) + ": " +
                            std::string(control::to_string(e.rejection)));
    }
  }

  /// State changes, and telemetry at the daemon's 100 Hz.
  void publish(const control::TelemetrySample& s, double sample_unix_s) {
    last_t_s_ = s.t_s;
    if (s.state != published_state_ && start_t_s_ >= 0.0) {
      published_state_ = s.state;
      const int done = static_cast<int>(recorder_.repetitions().size());
      notify_("session", json::session_state_event(kSessionId, session_.patient_pseudonym, s.state,
                                                   done, plan_.spec().cycles, s.t_s - start_t_s_));
    }
    if (s.t_s - last_telemetry_t_s_ >= 0.01 - 1e-9) {
      last_telemetry_t_s_ = s.t_s;
      notify_("telemetry", json::telemetry(s, sample_unix_s));
    }
  }

  const core::Plan& plan_;
  std::size_t axis_;
  json::SessionContext session_;
  Notify notify_;
  bool recording_ = false;
  double start_t_s_ = -1.0, last_t_s_ = 0.0, last_telemetry_t_s_ = -1.0;
  SessionState published_state_ = SessionState::ready;
};

void write_telemetry_csv(const std::string& path, const std::vector<session::CsvRow>& rows,
                         double rate_hz) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("--telemetry-csv: cannot write '" + path + "'");
  out << session::telemetry_csv(rows, rate_hz);
  if (!out) throw std::runtime_error("--telemetry-csv: writing '" + path + "' failed");
}

/// Drives the engine: on simulated time in this thread (`--fast`), or by the real-time loop.
class Driver {
 public:
  Driver(DeviceStack& device, bool fast) : device_(device), fast_(fast) {
    if (fast_) {
      t_s_ = device_.use_stepped_simulator();
      device_.set_trace_clock([this] { return t_s_; });
    } else {
      control::LoopOptions lo;
      lo.rate_hz = device.rate_hz();
      loop_ = std::make_unique<control::ControlLoop>(device.engine(), lo);
      device_.set_trace_clock([this] { return loop_->now_s(); });
      control::ControlLoop::AfterCycle hook;
      if (device_.simulated()) {
        (void)device_.use_stepped_simulator();
        hook = [this](double t_s) { device_.step_simulation(t_s); };
      }
      report_ = loop_->start(std::move(hook));
    }
  }
  ~Driver() {
    if (loop_) loop_->stop();
  }
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  /// Runs about `seconds` of loop time, draining the rings as it goes.
  void run_for(double seconds, Collector& collector) {
    if (fast_) {
      const double dt = 1.0 / device_.rate_hz();
      const auto n = static_cast<long>(std::ceil(seconds / dt));
      for (long k = 0; k < n; ++k) {
        t_s_ += dt;
        device_.engine().cycle(t_s_);
        device_.step_simulation(t_s_);
        if (k % 64 == 0) collector.drain(device_.engine(), now_s());
      }
    } else {
      const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
      while (std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        collector.drain(device_.engine(), now_s());
      }
    }
    collector.drain(device_.engine(), now_s());
  }

  /// The loop's time now (simulated or monotonic).
  [[nodiscard]] double now_s() const noexcept { return fast_ ? t_s_ : loop_->now_s(); }

  [[nodiscard]] nlohmann::json loop_json() const {
    if (fast_) {
      control::LoopStats s;
      s.rate_hz = device_.rate_hz();
      s.cycles = device_.engine().cycles();
      nlohmann::json j = json::loop_stats(s);
      j["clock"] = "simulated";
      return j;
    }
    nlohmann::json j = json::loop_stats(loop_->stats());
    j["clock"] = "monotonic";
    j["sched_fifo"] = report_.sched_fifo;
    if (!report_.sched_fifo) j["sched_error"] = report_.sched_error;
    return j;
  }
  void stop() {
    if (loop_) loop_->stop();
  }

 private:
  DeviceStack& device_;
  bool fast_;
  double t_s_ = 0.0;
  std::unique_ptr<control::ControlLoop> loop_;
  rt::RealtimeReport report_;
};

/// What the master's transport did: frames it took in (after the receive filters) and the
/// link failures it met, with the last one's message.
nlohmann::json bus_json(DeviceStack& device) {
  const canopen::Master& m = device.master();
  const canopen::TransportHealth& h = m.transport_health();
  nlohmann::json j = {{"frames_received", m.frames_received()},
                      {"send_errors", h.send_errors},
                      {"receive_errors", h.receive_errors},
                      {"bus_load", device.bus_load()}};
  if (h.last_error) j["last_error"] = h.last_error.message();
  return j;
}

bool submit(control::SessionEngine& engine, control::CommandKind kind, const core::Plan* plan,
            const safety::SafetyLimits& limits) {
  static std::uint64_t next_id = 1;
  control::Command c;
  c.kind = kind;
  c.id = next_id++;
  c.plan = plan;
  c.session_id = Collector::kSessionId;
  c.patient_limits = limits;
  return engine.submit(c);
}

}  // namespace

void RunOptions::add_to(CLI::App& app) {
  plan.add_to(app);
  app.add_option("--can", can_uri,
                 "CAN bus of real hardware (socketcan:can0, udp:127.0.0.1:PORT); default: the "
                 "simulated device");
  app.add_flag("--sim", sim, "run on the built-in simulated device (the default)");
  app.add_option("--seed", seed, "simulator random seed (default 1)");
  app.add_flag("--fast", fast,
               "run the same loop on simulated time, as fast as the CPU allows (simulator only)");
  app.add_option("--inject", injects,
                 "simulated fault KIND[:NODE]@SECONDS after the session starts, repeatable");
  app.add_option("--can-log", can_log, "write the bus traffic as a candump log");
  app.add_option("--telemetry-csv", telemetry_csv, "write the measured motion as CSV");
  app.add_option("--geometry", geometry_path, "geometry TOML (default: the paper's prototype)");
  app.add_option("--rate-hz", rate_hz, "control loop rate, 100..1000 Hz (default 500)");
  app.add_option("--feedback-timeout-ms", feedback_timeout_ms,
                 "a drive's feedback may be missing this long before the session stops, "
                 "1..1000 ms (default 10, as [safety] feedback_timeout_ms)");
  app.add_option("--master-heartbeat-consumer-ms", master_heartbeat_consumer_ms,
                 "the nodes stop by themselves this long after the master's last heartbeat, "
                 "100..2000 ms (default 150, as [device] master_heartbeat_consumer_ms)");
  app.add_option("--patient", patient,
                 "the patient's pseudonymous id, for the DDS reports (default: none)");
  app.add_flag("--no-dds", no_dds, "publish nothing on DDS");
  app.add_option("--dds-domain", dds_domain, "DDS domain id (default 0)")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-profile", dds_profile,
                 "Fast DDS XML profile file (default: the one shipped in idl/)");
  app.add_option("--dds-participant-profile", dds_participant_profile,
                 "participant profile (default: ankle_loopback on the simulated device, else "
                 "ankle_network)");
  app.add_option("--device-id", device_id, "the device's DDS id (default: ankle-HOSTNAME)");
  app.add_option("--timeout-s", timeout_s,
                 "give up after this much loop time (default: plan duration + 30 s)");
}

int run_session(const RunOptions& o) {
  if (!o.can_uri.empty() && o.sim) throw cli::UsageError("--sim and --can exclude each other");
  if (!o.can_uri.empty() && (o.fast || !o.injects.empty()))
    throw cli::UsageError("--fast and --inject need the simulated device");
  if (!(o.rate_hz >= 100.0 && o.rate_hz <= 1000.0))
    throw cli::UsageError("--rate-hz: must lie in 100..1000");
  if (o.feedback_timeout_ms != 0.0 &&
      !(o.feedback_timeout_ms >= 1.0 && o.feedback_timeout_ms <= 1000.0))
    throw cli::UsageError("--feedback-timeout-ms: must lie in 1..1000");
  if (o.master_heartbeat_consumer_ms < 100 || o.master_heartbeat_consumer_ms > 2000)
    throw cli::UsageError("--master-heartbeat-consumer-ms: must lie in 100..2000");
  DeviceOptions d;
  d.master_heartbeat_consumer_ms = o.master_heartbeat_consumer_ms;
  if (o.feedback_timeout_ms != 0.0) d.limits.feedback_timeout_s = o.feedback_timeout_ms * 1e-3;
  d.can_uri = o.can_uri;
  d.sim.seed = o.seed;
  d.can_log_path = o.can_log;
  d.rate_hz = o.rate_hz;
  if (!o.geometry_path.empty()) d.geometry = config::load_geometry_file(o.geometry_path);
  d.limits = safety::device_limits(d.geometry, d.limits);  // the file's ROM and stroke
  std::vector<sim::FaultSpec> faults;
  for (const auto& text : o.injects) {
    try {
      faults.push_back(sim::parse_fault(text));
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(std::string("--inject: ") + e.what());
    }
  }
  auto plan = std::make_unique<core::Plan>(o.plan.plan());
  const core::Kinematics kinematics(d.geometry);
  const auto violations =
      core::check_plan(*plan, kinematics, d.limits.rom,
                       {d.limits.angular_speed_rad_s, d.limits.angular_accel_rad_s2});
  if (!violations.empty()) {
    // A plan out of limits is refused before anything moves (docs/safety.md).
    nlohmann::json refused = {{"state", "refused"},
                              {"violations", json::timed_violations(violations)}};
    std::cout << refused.dump(2) << '\n';
    return kExitUsage;
  }

  DdsSetup dds_setup;
  dds_setup.enabled = !o.no_dds;
  dds_setup.domain_id = o.dds_domain;
  dds_setup.profile_file = o.dds_profile;
  dds_setup.participant_profile = o.dds_participant_profile;
  dds_setup.device_id = o.device_id;
  const std::unique_ptr<dds::DdsPublisher> dds = start_dds(dds_setup, o.can_uri.empty(), o.can_uri);
  Collector::Notify notify;
  if (dds)
    notify = [p = dds.get()](const std::string& topic, const nlohmann::json& params) {
      p->notify(topic, params);
    };

  DeviceStack device(d);
  Driver driver(device, o.fast);
  control::SessionEngine& engine = device.engine();
  Collector collector(*plan, device.kinematics(), o.rate_hz, o.patient, notify);
  // Running the command is the operator's explicit act: it resets the start-up latch and homes,
  // once the I/O node has reported the strap.
  driver.run_for(0.1, collector);
  (void)submit(engine, control::CommandKind::reset, nullptr, d.limits);
  (void)submit(engine, control::CommandKind::load, plan.get(), d.limits);
  (void)submit(engine, control::CommandKind::home, nullptr, d.limits);
  for (int k = 0; k < 200 && collector.state_ != SessionState::ready; ++k)
    driver.run_for(0.05, collector);
  if (collector.state_ != SessionState::ready) {
    std::cerr << "ankled: error: homing did not reach the neutral pose (state "
              << control::to_string(collector.state_) << ")\n";
    for (const auto& r : collector.rejections_)
      std::cerr << "ankled: rejected " << r << '\n';
    return kExitSafety;
  }
  for (const auto& f : faults)
    device.inject_after(f, f.at_s);
  (void)submit(engine, control::CommandKind::start, nullptr, d.limits);
  const double limit_s = o.timeout_s > 0 ? o.timeout_s : plan->duration_s() + 30.0;
  double elapsed = 0.0;
  bool safety_pause = false;
  while (elapsed < limit_s) {
    driver.run_for(0.1, collector);
    elapsed += 0.1;
    if (control::is_terminal(collector.state_)) break;
    // Headless, nobody can resume a pause the supervisor asked for: end the session there.
    if (collector.state_ == SessionState::paused && !safety_pause) {
      safety_pause = true;
      driver.run_for(0.5, collector);
      (void)submit(engine, control::CommandKind::stop, nullptr, d.limits);
    }
  }
  // Keep the device in the safe state a moment longer: the reaction reaches the trace, and
  // slower detectors (heartbeat consumer) log their events too.
  driver.run_for(collector.state_ == SessionState::aborted ? 0.5 : 0.05, collector);
  driver.stop();
  device.flush_trace();
  if (const auto& h = device.master().transport_health(); h.last_error)
    std::cerr << "ankled: CAN transport " << o.can_uri << ": " << h.send_errors << " send and "
              << h.receive_errors << " receive error(s), the last: " << h.last_error.message()
              << '\n';
  collector.finish();
  // Subscribers get the summary before the process goes.
  if (dds) dds->flush(std::chrono::milliseconds(3000));

  const SessionState final_state = collector.state_;
  nlohmann::json reps = nlohmann::json::array();
  for (const auto& r : collector.recorder_.repetitions())
    reps.push_back(json::repetition(r));
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : collector.session_events())
    events.push_back(json::safety_event(e));
  nlohmann::json summary = {
      {"state", std::string(control::to_string(final_state))},
      {"cycles_done", static_cast<int>(collector.recorder_.repetitions().size())},
      {"cycles_planned", plan->spec().cycles},
      {"repetitions", reps},
      {"safety_events", events},
      {"loop", driver.loop_json()},
      {"max_tracking_error_mm", collector.recorder_.max_tracking_error_mm()},
      {"plan", json::plan_spec(plan->spec())},
      {"device", device.simulated() ? "simulated" : "hardware"},
      {"bus", bus_json(device)}};
  if (!collector.rejections_.empty()) summary["rejected_commands"] = collector.rejections_;
  if (elapsed >= limit_s && !control::is_terminal(final_state)) summary["timed_out"] = true;
  if (!o.telemetry_csv.empty()) write_telemetry_csv(o.telemetry_csv, collector.rows_, o.rate_hz);
  std::cout << summary.dump(2) << '\n';
  if (final_state == SessionState::completed) return kExitCompleted;
  return kExitSafety;
}

}  // namespace ankle::daemon
