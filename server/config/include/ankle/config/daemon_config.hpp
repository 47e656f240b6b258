// The daemon's configuration file (TOML): [server], [device], [loop], [dds] and [safety], plus the
// mechanism's [geometry] and [limits] (geometry_toml.hpp) and the bus description's
// [[bus.node]] tables (docs/can.md). Units in the key names; every
// error names file:line:col and the key; unknown keys are refused.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/canopen/bus_description.hpp"
#include "ankle/core/geometry.hpp"
#include "ankle/device/loop_rate.hpp"
#include "ankle/safety/supervisor.hpp"
#include "ankle/sim/patient_effort.hpp"

namespace ankle::config {

/// How `ankled` ([dds], [device] id) and `ankled run` (its --dds-* options) start DDS
/// (server/daemon's start_dds).
struct DdsSettings {
  bool enabled = true;
  int domain_id = 0;
  std::string profile_file;         ///< empty: the profile file shipped in idl/
  std::string participant_profile;  ///< empty: ankle_loopback simulated, else ankle_network
  std::string device_id;            ///< empty: "ankle-" + the host name
  /// DDS Security: the device's directory of scripts/dds-security-init.sh; empty: plain DDS.
  std::string security_dir;
};

struct DaemonConfig {
  core::Geometry geometry = core::Geometry::paper_default();
  // [server]
  std::string listen = "127.0.0.1:8080";
  std::string data_dir;  ///< empty: $XDG_STATE_HOME/ankled or ~/.local/state/ankled
  std::string web_dir;   ///< empty: config::shipped_web_dir() (installed or source tree)
  double token_lifetime_s = 12 * 3600.0;
  std::vector<std::string> allowed_origins;
  int max_connections = 128;
  int reserved_connections = 16;  ///< beyond the limits: the e-stop and /health only
  int max_connections_per_address = 32;
  int header_timeout_s = 5;  ///< accept to the first request's last header byte
  int idle_timeout_s = 30;   ///< between requests on a keep-alive connection
  int io_threads = 1;        ///< HTTP I/O threads (the e-stop and GET /device run there)
  int heavy_workers = 2;     ///< threads for plan builds, previews, CSV exports, metrics
  int heavy_queue = 4;       ///< heavy requests waiting beyond those (503 past it)
  std::string tls_cert_file, tls_key_file;  ///< both set: HTTPS and WSS only
  // [device]
  std::string can;                              ///< empty: the built-in simulated device
  double rate_hz = daemon::kDefaultLoopRateHz;  ///< DeviceOptions::rate_hz (loop_rate.hpp)
  std::uint64_t sim_seed = 1;
  /// [device.sim_patient_end_deg]: where the simulated patient's passive range ends, per
  /// direction; 0 (not given): 1° inside the device's ROM.
  core::RomLimits sim_patient_end{};
  /// [device.sim_patient]: the simulated patient's voluntary effort per pose axis (tables
  /// plantarflexion_dorsiflexion, inversion_eversion, adduction_abduction), the drives'
  /// position-loop stiffness (unset: sim::SimConfig's rule) and the largest leg force the
  /// effort is delivered up to, and the patient's relaxed lead-in at each session's start
  /// (rest_s, docs/training-modes.md).
  std::array<sim::EffortScript, 3> sim_effort{};
  double sim_effort_rest_s = 0.0;
  std::optional<double> sim_drive_stiffness_n_mm;
  double sim_max_leg_force_n = 280.0;
  /// Every node's heartbeat consumer time for the master (0x1016:01, docs/can.md): how long a
  /// node waits for the master's heartbeat (every 50 ms) before it protects itself.
  int master_heartbeat_consumer_ms = 150;
  // [loop]
  bool sched_fifo = true;
  int priority = 80;
  bool lock_memory = true;
  int cpu = -1;                   ///< pin the loop thread to this CPU (-1: not pinned)
  int cpu_wakeup_latency_us = 0;  ///< PM QoS limit on idle-state exit latency (-1: none asked)
  // [dds], and [device] id
  DdsSettings dds;
  // [safety]: the device limits; a patient's may only lower them.
  safety::SafetyLimits limits;
  /// A plan must stay this far inside every ROM limit (the run-time check has none), so a
  /// plan at the limit does not trip it on the servo's overshoot.
  double plan_margin_deg = 0.5;
  double max_session_s = 2 * 3600.0;  ///< longest plan a session or a preview may have
  // [[bus.node]]: the nodes the master boots; none given: the simulated device.
  canopen::BusDescription bus = canopen::BusDescription::simulated();
};

[[nodiscard]] DaemonConfig parse_daemon_config(std::string_view toml_text,
                                               std::string_view source = "<string>");
[[nodiscard]] DaemonConfig load_daemon_config(const std::filesystem::path& path);
/// The bus description of a configuration file (the whole file is checked, as ankled checks
/// it), for the programs that share the daemon's description: ankle-sim, ankled run.
[[nodiscard]] canopen::BusDescription load_bus_description(const std::filesystem::path& path);
/// The whole default configuration, commented (`ankled --print-default-config`).
[[nodiscard]] std::string default_daemon_config_toml();

}  // namespace ankle::config
