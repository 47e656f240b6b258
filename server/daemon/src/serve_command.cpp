#include "serve_command.hpp"

#include "ankle/http/prometheus_text.hpp"

#include <systemd/sd-daemon.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>

#include "ankle/api/api.hpp"
#include "ankle/config/daemon_config.hpp"
#include "ankle/config/shipped_files.hpp"
#include "ankle/device/log.hpp"
#include "ankle/http/http_server.hpp"
#include "ankle/rt/realtime.hpp"
#include "ankle/service/boot_refusal.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"
#include "dds_setup.hpp"

namespace ankle::daemon {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

config::DaemonConfig load_config(const std::string& path) {
  return path.empty() ? config::DaemonConfig{} : config::load_daemon_config(path);
}

}  // namespace

std::string resolve_data_dir(const std::string& configured) {
  std::filesystem::path dir = configured;
  if (dir.empty()) {
    const char* state = std::getenv("XDG_STATE_HOME");
    const char* home = std::getenv("HOME");
    if (state != nullptr && *state != '\0') {
      dir = std::filesystem::path(state) / "ankled";
    } else if (home != nullptr && *home != '\0') {
      dir = std::filesystem::path(home) / ".local" / "state" / "ankled";
    } else {
      dir = "/var/lib/ankled";
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("data directory '" + dir.string() + "': " + ec.message());
  return dir.string();
}

int serve(const ServeOptions& o) {
  config::DaemonConfig c = load_config(o.config_path);
  if (!o.listen.empty()) c.listen = o.listen;
  if (!o.data_dir.empty()) c.data_dir = o.data_dir;
  if (!o.web_dir.empty()) c.web_dir = o.web_dir;
  if (o.simulate) c.can.clear();
  if (c.web_dir.empty()) c.web_dir = config::shipped_web_dir().string();
  const auto colon = c.listen.rfind(':');
  if (colon == std::string::npos) throw std::runtime_error("--listen: expected HOST:PORT");
  ServerOptions so;
  so.host = c.listen.substr(0, colon);
  try {
    const int port = std::stoi(c.listen.substr(colon + 1));
    if (port < 0 || port > 65535) throw std::out_of_range("port");
    so.port = static_cast<std::uint16_t>(port);
  } catch (const std::exception&) {
    throw std::runtime_error("--listen: bad port in '" + c.listen + "'");
  }
  so.max_connections = c.max_connections;
  so.reserved_connections = c.reserved_connections;
  so.max_connections_per_address = c.max_connections_per_address;
  so.header_timeout = std::chrono::seconds(c.header_timeout_s);
  so.idle_timeout = std::chrono::seconds(c.idle_timeout_s);
  so.threads = c.io_threads;
  so.heavy_workers = c.heavy_workers;
  so.heavy_queue = static_cast<std::size_t>(c.heavy_queue);
  so.tls_cert_file = c.tls_cert_file;
  so.tls_key_file = c.tls_key_file;

  const std::string data_dir = resolve_data_dir(c.data_dir);
  store::Store db((std::filesystem::path(data_dir) / "ankled.db").string());
  const int interrupted = db.mark_interrupted();
  if (interrupted > 0) log::warn("sessions_interrupted", {{"count", interrupted}});

  DeviceOptions d;
  d.can_uri = c.can;
  d.sim.seed = c.sim_seed;
  d.sim.patient.end_of_range = sim::PatientParameters::default_end_of_range(c.limits.rom);
  for (const core::RomField& f : core::kRomFields)
    if (c.sim_patient_end.*f.member > 0.0)
      d.sim.patient.end_of_range.*f.member = c.sim_patient_end.*f.member;
  d.sim.patient.effort = c.sim_effort;
  d.sim.patient.effort_rest_s = c.sim_effort_rest_s;
  d.sim.drive_stiffness_n_per_mm = c.sim_drive_stiffness_n_mm;
  d.sim.max_leg_force_n = c.sim_max_leg_force_n;
  d.rate_hz = c.rate_hz;
  d.master_heartbeat_consumer_ms = c.master_heartbeat_consumer_ms;
  d.geometry = c.geometry;
  d.bus = c.bus;
  d.limits = c.limits;
  control::LoopOptions lo;
  lo.try_sched_fifo = c.sched_fifo;
  lo.priority = c.priority;
  lo.lock_memory = c.lock_memory;
  lo.cpu = c.cpu;

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  std::optional<rt::CpuWakeupLatency> wakeup_latency;
  if (c.cpu_wakeup_latency_us >= 0) {
    wakeup_latency.emplace(c.cpu_wakeup_latency_us);
    if (!wakeup_latency->held())
      log::warn("cpu_wakeup_latency_not_limited", {{"error", wakeup_latency->error()}});
  }
  // Made before the device and so destroyed after it: the hub feeds it to the end.
  StoreOutbox outbox(db, {d.limits.rom, d.limits.force_n});
  const std::unique_ptr<dds::DdsPublisher> dds =
      start_dds(c.dds, c.can.empty(), c.can, db.instance_uuid(), &outbox);
  // DDS listens from the first notification, and each record the store keeps (the boot's
  // restart event too) goes into the clinic's outbox in the record's own transaction.
  std::vector<DeviceService::Listener> listeners;
  DeviceService::ClinicRecords records;
  if (dds) {
    listeners.emplace_back([p = dds.get()](const session::Notification& n) { p->notify(n); });
    records = clinic_records(device_id(c.dds));
  }
  DeviceService device(d, lo, db, std::move(listeners), std::move(records));
  ApiOptions ao;
  ao.web_dir = c.web_dir;
  ao.token_lifetime_s = c.token_lifetime_s;
  ao.allowed_origins = c.allowed_origins;
  ao.plan_margin_deg = c.plan_margin_deg;
  ao.max_session_s = c.max_session_s;
  ao.device_id = device_id(c.dds);
  Api api(device, db, ao);
  HttpApp app;
  app.handle = [&api](const HttpRequest& r) { return api.handle(r); };
  app.lane = [&api](const HttpRequest& r) { return api.lane(r); };
  app.answer_at_once = [&api](const HttpRequest& r) { return api.answer_at_once(r); };
  app.authenticated = [&api](const HttpRequest& r) { return api.authenticated(r); };
  app.ws_accept = [&api](const HttpRequest& r) { return api.accept_websocket(r); };
  HttpServer server(so, std::move(app));
  api.set_http_metrics([&server, &dds] {
    std::string text = server.metrics_text();
    if (dds) {
      const dds::PublisherStats st = dds->stats();
      prometheus::counter(text, "ankled_dds_samples_written_total", "DDS samples written.",
                          static_cast<double>(st.samples_written));
      prometheus::counter(text, "ankled_dds_dropped_total",
                          "Telemetry notifications DDS had no room for.",
                          static_cast<double>(st.notifications_dropped));
      prometheus::counter(text, "ankled_dds_outbox_errors_total",
                          "Clinic outbox records not read, deleted or sent (one too long for a "
                          "DDS sample stays, counted at each resend).",
                          static_cast<double>(st.outbox_errors));
    }
    return text;
  });

  const std::string url = std::string(server.tls() ? "https://" : "http://") + so.host + ":" +
                          std::to_string(server.port()) + "/";
  log::info(
      "started",
      {{"device", device.simulated() ? "simulated" : c.can}, {"data_dir", data_dir}, {"url", url}});
  if (db.user_count() == 0)
    log::warn("no_users",
              {{"msg",
                "no users yet: create the first admin with: echo 'PASSWORD' | ankled user "
                "add NAME --role admin --password-stdin" +
                    (o.data_dir.empty() ? "" : " --data-dir " + o.data_dir)}});
  const BootRefusal* refusal = device.refusal();
  if (refusal == nullptr)
    log::info("drives_disabled", {{"msg",
                                   "drives stay disabled until a therapist resets and "
                                   "homes"}});
  std::cout << "ankled: tablet UI at " << url << std::endl;
  if (refusal != nullptr)
    std::cerr << "ankled: error: the device did not boot: " << refusal->message
              << "\nankled: serving the refusal (GET /api/v1/device); nothing can move until it "
                 "is fixed and ankled restarted"
              << std::endl;

  // Ready either way: a refused device is a stable state the API reports, not a start-up
  // failure for systemd to retry (each retry would reset the nodes again to the same refusal).
  const std::string status = refusal != nullptr ? "STATUS=device refused: " + refusal->message
                                                : std::string("STATUS=serving");
  (void)sd_notify(0, ("READY=1\n" + status).c_str());
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  auto last_ping = std::chrono::steady_clock::now();
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    // The watchdog is fed only while the control loop answers (its telemetry is live), or,
    // with no loop at all, while this process serves the refusal.
    if (watchdog && std::chrono::steady_clock::now() - last_ping >
                        std::chrono::microseconds(watchdog_usec / 2)) {
      if (refusal != nullptr || device.status().live) (void)sd_notify(0, "WATCHDOG=1");
      last_ping = std::chrono::steady_clock::now();
    }
  }
  (void)sd_notify(0, "STOPPING=1");
  log::info("stopping");
  server.stop();
  if (dds) dds->flush(std::chrono::milliseconds(1000));
  return 0;
}

int user_add(const UserAddOptions& o) {
  const auto role = store::role_from_string(o.role);
  if (!role) throw std::runtime_error("--role: expected therapist, observer or admin");
  if (!o.password_stdin)
    throw std::runtime_error("give the password on stdin with --password-stdin");
  std::string password;
  std::getline(std::cin, password);
  config::DaemonConfig c = load_config(o.config_path);
  if (!o.data_dir.empty()) c.data_dir = o.data_dir;
  store::Store db((std::filesystem::path(resolve_data_dir(c.data_dir)) / "ankled.db").string());
  const store::User u = db.add_user(o.name, *role, password);
  std::cout << "ankled: user '" << u.name << "' (" << store::to_string(u.role) << ") added\n";
  return 0;
}

}  // namespace ankle::daemon
