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
#include "ankle/config/daemon_config.hpp"
#include "ankle/config/geometry_toml.hpp"
#include "ankle/control/control_loop.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/motion_series.hpp"
#include "ankle/core/units.hpp"
#include "ankle/device/device_stack.hpp"
#include "ankle/device/loop_driver.hpp"
#include "ankle/json/control_json.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/recording/telemetry_csv.hpp"
#include "ankle/session/session_monitor.hpp"
#include "dds_setup.hpp"

namespace ankle::daemon {
namespace {

using control::SessionState;

/// The user running the command: who "started" the session in its DDS reports.
std::string login_name() {
  if (const passwd* pw = getpwuid(geteuid()); pw != nullptr && pw->pw_name != nullptr)
    return pw->pw_name;
  return "";
}

/// `ankled run`'s sink: what its report and CSV need, and the notifications for DDS (the same
/// typed notifications as the daemon's hub publishes, from the same SessionMonitor).
class RunReport final : public session::SessionSink {
 public:
  using Notify = std::function<void(const session::Notification& notification)>;
  explicit RunReport(Notify notify) : notify_(std::move(notify)) {}

  /// The safety events from the session's start on (not the start-up latch before it).
  [[nodiscard]] std::vector<safety::SafetyEvent> session_events() const {
    std::vector<safety::SafetyEvent> out;
    for (const auto& e : safety_)
      if (start_t_s_ >= 0.0 && e.t_s >= start_t_s_) out.push_back(e);
    return out;
  }
  /// Takes the recorder's results of `a`: at its end, or of a session that did not end.
  void keep(const session::MonitoredSession& a) {
    repetitions_ = a.recorder->repetitions();
    max_tracking_error_mm_ = a.recorder->max_tracking_error_mm();
  }

  std::vector<session::TelemetryRow> rows_;
  std::vector<std::string> rejections_;
  std::vector<session::RepetitionReport> repetitions_;
  double max_tracking_error_mm_ = 0.0;

 private:
  void notify(session::Notification notification) override {
    if (notify_) notify_(notification);
  }
  void acknowledged(const control::LoopEvent& ack) override {
    if (ack.rejection != control::Rejection::none)
      rejections_.push_back(std::string(control::to_string(ack.command)) + ": " +
                            std::string(control::to_string(ack.rejection)));
  }
  void started(const session::MonitoredSession& a) override { start_t_s_ = a.started_t_s; }
  void recorded(const session::MonitoredSession& a, const control::TelemetrySample& s) override {
    rows_.push_back(session::recorded_row(s, a.info.axis(), 0.0));
  }
  void safety_event(const safety::SafetyEvent& e,
                    const store::SafetyEventRecord& /*record*/) override {
    safety_.push_back(e);
  }
  void finished(const session::MonitoredSession& a, const std::string& /*reason*/,
                double /*elapsed_s*/, double /*ended_unix_s*/) override {
    keep(a);
  }
  Notify notify_;
  std::vector<safety::SafetyEvent> safety_;
  double start_t_s_ = -1.0;
};

void write_telemetry_csv(const std::string& path, const std::vector<session::TelemetryRow>& rows,
                         double rate_hz) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("--telemetry-csv: cannot write '" + path + "'");
  out << session::telemetry_csv(rows, rate_hz);
  if (!out) throw std::runtime_error("--telemetry-csv: writing '" + path + "' failed");
}

/// The loop's counters and clock for the report.
nlohmann::json loop_json(const LoopDriver& driver) {
  nlohmann::json j = json::loop_stats(driver.stats());
  if (driver.clock() == LoopDriver::Clock::simulated) {
    j["clock"] = "simulated";
    return j;
  }
  j["clock"] = "monotonic";
  j["sched_fifo"] = driver.realtime().sched_fifo;
  if (!driver.realtime().sched_fifo) j["sched_error"] = driver.realtime().sched_error;
  return j;
}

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

/// The one session `ankled run` runs.
constexpr std::uint64_t kSessionId = 1;

bool submit(control::SessionEngine& engine, control::CommandKind kind, const core::Plan* plan,
            const safety::SafetyLimits& limits) {
  static std::uint64_t next_id = 1;
  control::Command c;
  c.kind = kind;
  c.id = next_id++;
  c.plan = plan;
  c.session_id = kSessionId;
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
  app.add_option("--bus-config", bus_config,
                 "an ankled configuration file whose [[bus.node]] tables describe the bus "
                 "(default: the built-in description of the simulated device)");
  app.add_option("--rate-hz", rate_hz, "control loop rate, " + loop_rate_range() + " Hz")
      ->capture_default_str();
  app.add_option("--feedback-timeout-ms", feedback_timeout_ms,
                 "a drive's feedback may be missing this long before the session stops, "
                 "1..1000 ms (default 10, as [safety] feedback_timeout_ms)");
  app.add_option("--force-missing-ms", force_missing_ms,
                 "a load cell may be silent 3 cycles and this long before the session stops, "
                 "0..1000 ms (default 0, as [safety] force_missing_ms)");
  app.add_option("--master-heartbeat-consumer-ms", master_heartbeat_consumer_ms,
                 "the nodes stop by themselves this long after the master's last heartbeat, "
                 "100..2000 ms (default 150, as [device] master_heartbeat_consumer_ms)");
  app.add_option("--patient", patient,
                 "the patient's pseudonymous id, for the DDS reports (default: none)");
  app.add_flag_callback(
      "--no-dds", [this] { dds.enabled = false; }, "publish nothing on DDS");
  app.add_option("--dds-domain", dds.domain_id, "DDS domain id (default 0)")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-profile", dds.profile_file,
                 "Fast DDS XML profile file (default: the one shipped in idl/)");
  app.add_option("--dds-participant-profile", dds.participant_profile,
                 "participant profile (default: ankle_loopback on the simulated device, else "
                 "ankle_network)");
  app.add_option("--device-id", dds.device_id, "the device's DDS id (default: ankle-HOSTNAME)");
  app.add_option("--dds-security", dds.security_dir,
                 "DDS Security: the device's directory made by scripts/dds-security-init.sh "
                 "(default: plain DDS)");
  app.add_option("--timeout-s", timeout_s,
                 "give up after this much loop time (default: plan duration + 30 s)");
}

int run_session(const RunOptions& o) {
  if (!o.can_uri.empty() && o.sim) throw cli::UsageError("--sim and --can exclude each other");
  if (!o.can_uri.empty() && (o.fast || !o.injects.empty()))
    throw cli::UsageError("--fast and --inject need the simulated device");
  if (!loop_rate_allowed(o.rate_hz))
    throw cli::UsageError("--rate-hz: must lie in " + loop_rate_range());
  if (o.feedback_timeout_ms != 0.0 &&
      !(o.feedback_timeout_ms >= 1.0 && o.feedback_timeout_ms <= 1000.0))
    throw cli::UsageError("--feedback-timeout-ms: must lie in 1..1000");
  if (!(o.force_missing_ms >= 0.0 && o.force_missing_ms <= 1000.0))
    throw cli::UsageError("--force-missing-ms: must lie in 0..1000");
  if (o.master_heartbeat_consumer_ms < 100 || o.master_heartbeat_consumer_ms > 2000)
    throw cli::UsageError("--master-heartbeat-consumer-ms: must lie in 100..2000");
  DeviceOptions d;
  if (!o.geometry_path.empty()) {
    const config::Mechanism m = config::load_geometry_file(o.geometry_path);
    d.geometry = m.geometry;
    d.limits = m.limits;  // the file's ROM and stroke, the other limits' defaults
  }
  d.master_heartbeat_consumer_ms = o.master_heartbeat_consumer_ms;
  if (o.feedback_timeout_ms != 0.0) d.limits.feedback_timeout_s = o.feedback_timeout_ms * 1e-3;
  d.limits.force_missing_s = o.force_missing_ms * 1e-3;
  d.can_uri = o.can_uri;
  d.sim.seed = o.seed;
  d.can_log_path = o.can_log;
  d.rate_hz = o.rate_hz;
  if (!o.bus_config.empty()) d.bus = config::load_bus_description(o.bus_config);
  d.sim.patient.end_of_range = sim::PatientParameters::default_end_of_range(d.limits.rom);
  std::vector<sim::FaultSpec> faults;
  for (const auto& text : o.injects) {
    try {
      faults.push_back(sim::parse_fault(text));
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(std::string("--inject: ") + e.what());
    }
  }
  const auto plan = std::make_shared<const core::Plan>(o.plan.plan());
  const core::Kinematics kinematics(d.geometry);
  const auto violations =
      core::check_plan(*plan, kinematics, d.limits.rom, d.limits.stroke,
                       {d.limits.angular_speed_rad_s, d.limits.angular_accel_rad_s2});
  if (!violations.empty()) {
    // A plan out of limits is refused before anything moves (docs/safety.md).
    nlohmann::json refused = {{"state", "refused"},
                              {"violations", json::timed_violations(violations)}};
    std::cout << refused.dump(2) << '\n';
    return kExitUsage;
  }

  const std::unique_ptr<dds::DdsPublisher> dds = start_dds(o.dds, o.can_uri.empty(), o.can_uri,
                                                           /*store_instance=*/"");
  RunReport::Notify notify;
  if (dds) notify = [p = dds.get()](const session::Notification& n) { p->notify(n); };

  DeviceStack device(d);
  LoopDriver driver(device, o.fast ? LoopDriver::Clock::simulated : LoopDriver::Clock::monotonic);
  control::SessionEngine& engine = device.engine();
  RunReport report(notify);
  session::SessionMonitor monitor(device.kinematics(), device.rate_hz(), report);
  // Rings drained every 10 ms of loop time: the daemon's telemetry rate, on either clock.
  auto run_for = [&](double seconds) {
    driver.advance(seconds, 0.01,
                   [&] { (void)monitor.drain(engine, driver.now_s(), session::unix_now_s()); });
  };
  auto state = [&] {
    return monitor.latest() != nullptr ? monitor.latest()->state : SessionState::idle;
  };
  session::SessionInfo info;
  info.id = kSessionId;
  info.patient_pseudonym = o.patient;
  info.started_by = login_name();
  info.plan = plan;
  monitor.follow(std::move(info));
  // Running the command is the operator's explicit act: it resets the start-up latch and homes,
  // once the I/O node has reported the strap.
  run_for(0.1);
  (void)submit(engine, control::CommandKind::reset, nullptr, d.limits);
  (void)submit(engine, control::CommandKind::load, plan.get(), d.limits);
  (void)submit(engine, control::CommandKind::home, nullptr, d.limits);
  for (int k = 0; k < 200 && state() != SessionState::ready; ++k)
    run_for(0.05);
  if (state() != SessionState::ready) {
    std::cerr << "ankled: error: the move to neutral did not end at the neutral pose (state "
              << control::to_string(state()) << ")\n";
    for (const auto& r : report.rejections_)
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
    run_for(0.1);
    elapsed += 0.1;
    if (control::is_terminal(state())) break;
    // Headless, nobody can resume a pause the supervisor asked for: end the session there.
    if (state() == SessionState::paused && !safety_pause) {
      safety_pause = true;
      run_for(0.5);
      (void)submit(engine, control::CommandKind::stop, nullptr, d.limits);
    }
  }
  // Keep the device in the safe state a moment longer: the reaction reaches the trace, and
  // slower detectors (heartbeat consumer) log their events too.
  run_for(state() == SessionState::aborted ? 0.5 : 0.05);
  driver.stop();
  device.flush_trace();
  if (const auto& h = device.master().transport_health(); h.last_error)
    std::cerr << "ankled: CAN transport " << o.can_uri << ": " << h.send_errors << " send and "
              << h.receive_errors << " receive error(s), the last: " << h.last_error.message()
              << '\n';
  if (const session::MonitoredSession* a = monitor.active(); a != nullptr && a->started)
    report.keep(*a);
  // Subscribers get the summary before the process goes.
  if (dds) dds->flush(std::chrono::milliseconds(3000));

  const SessionState final_state = state();
  nlohmann::json reps = nlohmann::json::array();
  for (const auto& r : report.repetitions_)
    reps.push_back(json::repetition(r));
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : report.session_events())
    events.push_back(json::safety_event(e));
  nlohmann::json summary = {{"state", std::string(control::to_string(final_state))},
                            {"cycles_done", static_cast<int>(report.repetitions_.size())},
                            {"cycles_planned", plan->spec().cycles},
                            {"repetitions", reps},
                            {"safety_events", events},
                            {"loop", loop_json(driver)},
                            {"max_tracking_error_mm", report.max_tracking_error_mm_},
                            {"plan", json::plan_spec(plan->spec())},
                            {"device", device.simulated() ? "simulated" : "hardware"},
                            {"bus", bus_json(device)}};
  if (!report.rejections_.empty()) summary["rejected_commands"] = report.rejections_;
  if (elapsed >= limit_s && !control::is_terminal(final_state)) summary["timed_out"] = true;
  if (!o.telemetry_csv.empty()) write_telemetry_csv(o.telemetry_csv, report.rows_, o.rate_hz);
  std::cout << summary.dump(2) << '\n';
  if (final_state == SessionState::completed) return kExitCompleted;
  return kExitSafety;
}

}  // namespace ankle::daemon
