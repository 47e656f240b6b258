#include "ankle/config/geometry_toml.hpp"
#include "ankle/config/daemon_config.hpp"

#include <toml++/toml.h>
#include <array>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "bus_toml.hpp"
#include "toml_reader.hpp"

namespace ankle::config {
namespace {

using core::Vec3;

/// [geometry] into `g`, and [limits] (ROM, stroke) into `limits`; both validated.
void read(const toml::table& root, std::string_view source, core::Geometry& g,
          safety::SafetyLimits& limits) {
  const Reader r(root, source);
  r.only("geometry",
         {"base_radius_mm", "platform_radius_mm", "platform_twist_deg", "s_joint_height_mm",
          "base_joints_mm", "platform_joints_mm", "s_joint_center_mm", "ankle_center_mm"});
  r.only("limits", {"stroke_min_mm", "stroke_max_mm", "rom_deg"});
  r.only("limits.rom_deg",
         {"plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"});

  double base_radius_mm = 200.0, platform_radius_mm = 160.0, twist_deg = -60.0, height_mm = 353.0;
  r.number("geometry.base_radius_mm", base_radius_mm);
  r.number("geometry.platform_radius_mm", platform_radius_mm);
  r.number("geometry.platform_twist_deg", twist_deg);
  r.number("geometry.s_joint_height_mm", height_mm);
  g = core::Geometry::from_radii(core::mm_to_m(base_radius_mm), core::mm_to_m(platform_radius_mm),
                                 core::deg_to_rad(twist_deg), core::mm_to_m(height_mm));

  auto scale_points = [](std::array<Vec3, core::kLegCount>& pts) {
    for (auto& p : pts)
      p *= 1e-3;
  };
  if (r.points("geometry.base_joints_mm", g.base_joints_m)) scale_points(g.base_joints_m);
  if (r.points("geometry.platform_joints_mm", g.platform_joints_m))
    scale_points(g.platform_joints_m);
  if (r.point("geometry.s_joint_center_mm", g.s_joint_center_m)) g.s_joint_center_m *= 1e-3;
  if (r.node("geometry.s_joint_center_mm") != nullptr &&
      r.node("geometry.s_joint_height_mm") != nullptr)
    r.fail(r.node("geometry.s_joint_center_mm"), "geometry.s_joint_center_mm",
           "give either s_joint_center_mm or s_joint_height_mm, not both");
  if (r.point("geometry.ankle_center_mm", g.ankle_center_platform_m))
    g.ankle_center_platform_m *= 1e-3;

  double stroke_min_mm = -100.0, stroke_max_mm = 100.0;
  r.number("limits.stroke_min_mm", stroke_min_mm);
  r.number("limits.stroke_max_mm", stroke_max_mm);
  limits.stroke = {core::mm_to_m(stroke_min_mm), core::mm_to_m(stroke_max_mm)};

  for (const core::RomField& f : core::kRomFields) {
    double deg = core::rad_to_deg(limits.rom.*f.member);
    if (r.number("limits.rom_deg." + std::string(core::to_string(f.limit)), deg))
      limits.rom.*f.member = core::deg_to_rad(deg);
  }

  try {
    core::validate(g);
    core::validate(limits.rom, limits.stroke);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string(source) + ": " + e.what());
  }
}

/// The file's TOML; a syntax error names file:line:col.
toml::table parse_toml(std::string_view toml_text, std::string_view source) {
  try {
    return toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << source << ':' << e.source().begin.line << ':' << e.source().begin.column << ": "
        << e.description();
    throw ConfigError(out.str());
  }
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path.string() + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

Mechanism parse_geometry(std::string_view toml_text, std::string_view source) {
  const toml::table root = parse_toml(toml_text, source);
  Reader(root, source).only("", {"geometry", "limits"});
  Mechanism m;
  read(root, source, m.geometry, m.limits);
  return m;
}

Mechanism load_geometry_file(const std::filesystem::path& path) {
  return parse_geometry(read_file(path), path.string());
}

namespace {

/// [device.sim_patient] and its per-axis effort tables (docs/training-modes.md).
void read_sim_patient(const Reader& r, DaemonConfig& c) {
  static constexpr std::array<const char*, 3> kAxes = {"plantarflexion_dorsiflexion",
                                                       "inversion_eversion", "adduction_abduction"};
  const std::string base = "device.sim_patient";
  r.only(base, {"drive_stiffness_n_mm", "max_leg_force_n", "rest_s", kAxes[0], kAxes[1], kAxes[2]});
  double stiffness = 0.0;
  if (r.bounded(base + ".drive_stiffness_n_mm", stiffness, 0.0, 1e6))
    c.sim_drive_stiffness_n_mm = stiffness;
  r.bounded(base + ".max_leg_force_n", c.sim_max_leg_force_n, 1.0, 5000.0);
  r.bounded(base + ".rest_s", c.sim_effort_rest_s, 0.0, 60.0);
  for (std::size_t axis = 0; axis < kAxes.size(); ++axis) {
    const std::string t = base + "." + kAxes[axis];
    r.only(t, {"kind", "torque_nm", "start_s", "rise_s", "fatigue_per_s", "frequency_hz", "on_s",
               "off_s", "per_direction", "bursts_per_s", "seed"});
    sim::EffortScript& e = c.sim_effort[axis];
    std::string kind;
    if (r.string(t + ".kind", kind)) {
      const auto k = sim::effort_kind_from_string(kind);
      if (!k)
        r.fail(r.node(t + ".kind"), t + ".kind",
               "expected none, constant, ramp, sinusoid, contractions or bursts");
      e.kind = *k;
    }
    r.bounded(t + ".torque_nm", e.torque_nm, -sim::kMaxScriptedEffortNm, sim::kMaxScriptedEffortNm);
    r.bounded(t + ".start_s", e.start_s, 0.0, 1e6);
    r.bounded(t + ".rise_s", e.rise_s, 0.01, 60.0);
    r.bounded(t + ".fatigue_per_s", e.fatigue_per_s, 0.0, 1.0);
    r.bounded(t + ".frequency_hz", e.frequency_hz, 0.001, 5.0);
    r.bounded(t + ".on_s", e.on_s, 0.05, 60.0);
    r.bounded(t + ".off_s", e.off_s, 0.0, 60.0);
    double per_direction = e.per_direction;
    if (r.bounded(t + ".per_direction", per_direction, 0, 1000))
      e.per_direction = static_cast<int>(per_direction);
    r.bounded(t + ".bursts_per_s", e.bursts_per_s, 0.001, 10.0);
    double seed = 1;
    if (r.bounded(t + ".seed", seed, 0, 4294967295.0)) e.seed = static_cast<std::uint64_t>(seed);
  }
}

}  // namespace

DaemonConfig parse_daemon_config(std::string_view toml_text, std::string_view source) {
  const toml::table root = parse_toml(toml_text, source);
  const Reader r(root, source);
  r.only("", {"server", "device", "loop", "dds", "safety", "geometry", "limits", "bus"});
  r.only("server", {"listen", "data_dir", "web_dir", "token_lifetime_s", "allowed_origins",
                    "max_connections", "reserved_connections", "max_connections_per_address",
                    "header_timeout_s", "idle_timeout_s", "io_threads", "heavy_workers",
                    "heavy_queue", "tls_cert_file", "tls_key_file"});
  r.only("device", {"id", "can", "rate_hz", "sim_seed", "sim_patient_end_deg", "sim_patient",
                    "master_heartbeat_consumer_ms"});
  r.only("device.sim_patient_end_deg",
         {"plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"});
  r.only("dds", {"enabled", "domain_id", "profile_file", "participant_profile", "security"});
  r.only("loop", {"sched_fifo", "priority", "lock_memory", "cpu", "cpu_wakeup_latency_us"});
  r.only("safety",
         {"force_n", "fluctuation_std_n", "force_rate_n_s", "reversal_n", "tracking_error_mm",
          "angular_speed_deg_s", "angular_accel_deg_s2", "deadman_s", "feedback_timeout_ms",
          "force_missing_ms", "stuck_effort_n", "plan_margin_deg", "max_session_s"});
  DaemonConfig c;
  read(root, source, c.geometry, c.limits);
  read_sim_patient(r, c);
  c.bus = read_bus(r);
  for (const core::RomField& f : core::kRomFields) {
    double deg = 0.0;
    if (r.bounded("device.sim_patient_end_deg." + std::string(core::to_string(f.limit)), deg, 1.0,
                  90.0))
      c.sim_patient_end.*f.member = core::deg_to_rad(deg);
  }
  r.string("server.listen", c.listen);
  if (c.listen.rfind(':') == std::string::npos)
    r.fail(r.node("server.listen"), "server.listen", "expected HOST:PORT");
  r.string("server.data_dir", c.data_dir);
  r.string("server.web_dir", c.web_dir);
  r.bounded("server.token_lifetime_s", c.token_lifetime_s, 60.0, 30.0 * 86400.0);
  r.strings("server.allowed_origins", c.allowed_origins);
  const auto whole = [&r](const char* key, int& out, int lo, int hi) {
    double v = out;
    if (!r.bounded(key, v, lo, hi)) return;
    if (v != std::floor(v)) r.fail(r.node(key), key, "expected a whole number");
    out = static_cast<int>(v);
  };
  whole("server.max_connections", c.max_connections, 1, 10000);
  whole("server.reserved_connections", c.reserved_connections, 0, 1000);
  whole("server.max_connections_per_address", c.max_connections_per_address, 1, 10000);
  whole("server.header_timeout_s", c.header_timeout_s, 1, 60);
  whole("server.idle_timeout_s", c.idle_timeout_s, 1, 3600);
  whole("server.io_threads", c.io_threads, 1, 16);
  whole("server.heavy_workers", c.heavy_workers, 1, 64);
  whole("server.heavy_queue", c.heavy_queue, 0, 1000);
  r.string("server.tls_cert_file", c.tls_cert_file);
  r.string("server.tls_key_file", c.tls_key_file);
  if (c.tls_cert_file.empty() != c.tls_key_file.empty()) {
    const char* missing = c.tls_cert_file.empty() ? "server.tls_cert_file" : "server.tls_key_file";
    const char* given = c.tls_cert_file.empty() ? "server.tls_key_file" : "server.tls_cert_file";
    r.fail(r.node(given), missing, "TLS needs both a certificate and a key file");
  }
  r.string("device.id", c.dds.device_id);
  r.string("device.can", c.can);
  r.boolean("dds.enabled", c.dds.enabled);
  double domain = c.dds.domain_id;
  if (r.bounded("dds.domain_id", domain, 0, 232)) c.dds.domain_id = static_cast<int>(domain);
  r.string("dds.profile_file", c.dds.profile_file);
  r.string("dds.participant_profile", c.dds.participant_profile);
  r.string("dds.security", c.dds.security_dir);
  r.bounded("device.rate_hz", c.rate_hz, daemon::kMinLoopRateHz, daemon::kMaxLoopRateHz);
  double consumer_ms = c.master_heartbeat_consumer_ms;
  if (r.bounded("device.master_heartbeat_consumer_ms", consumer_ms, 100, 2000))
    c.master_heartbeat_consumer_ms = static_cast<int>(consumer_ms);
  double seed = 1;
  if (r.bounded("device.sim_seed", seed, 0, 4294967295.0))
    c.sim_seed = static_cast<std::uint64_t>(seed);
  r.boolean("loop.sched_fifo", c.sched_fifo);
  double prio = c.priority;
  if (r.bounded("loop.priority", prio, 1, 99)) c.priority = static_cast<int>(prio);
  r.boolean("loop.lock_memory", c.lock_memory);
  double cpu = c.cpu;
  if (r.bounded("loop.cpu", cpu, -1, 1023)) c.cpu = static_cast<int>(cpu);
  double wakeup = c.cpu_wakeup_latency_us;
  if (r.bounded("loop.cpu_wakeup_latency_us", wakeup, -1, 10000))
    c.cpu_wakeup_latency_us = static_cast<int>(wakeup);
  safety::SafetyLimits& l = c.limits;
  r.bounded("safety.force_n", l.force_n, 1.0, 5000.0);
  r.bounded("safety.fluctuation_std_n", l.fluctuation_std_n, 0.1, 1000.0);
  r.bounded("safety.force_rate_n_s", l.force_rate_n_s, 1.0, 1e6);
  r.bounded("safety.reversal_n", l.reversal_n, 1.0, 5000.0);
  double mm = l.tracking_error_m * 1e3;
  if (r.bounded("safety.tracking_error_mm", mm, 0.1, 50.0)) l.tracking_error_m = mm * 1e-3;
  double deg = core::rad_to_deg(l.angular_speed_rad_s);
  if (r.bounded("safety.angular_speed_deg_s", deg, 0.1, 180.0))
    l.angular_speed_rad_s = core::deg_to_rad(deg);
  deg = core::rad_to_deg(l.angular_accel_rad_s2);
  if (r.bounded("safety.angular_accel_deg_s2", deg, 0.1, 1000.0))
    l.angular_accel_rad_s2 = core::deg_to_rad(deg);
  r.bounded("safety.deadman_s", l.deadman_s, 0.2, 30.0);
  double ms = l.feedback_timeout_s * 1e3;
  if (r.bounded("safety.feedback_timeout_ms", ms, 1.0, 1000.0)) l.feedback_timeout_s = ms * 1e-3;
  ms = l.force_missing_s * 1e3;
  if (r.bounded("safety.force_missing_ms", ms, 0.0, 1000.0)) l.force_missing_s = ms * 1e-3;
  r.bounded("safety.stuck_effort_n", l.stuck_effort_n, 5.0, 1000.0);
  r.bounded("safety.plan_margin_deg", c.plan_margin_deg, 0.0, 5.0);
  r.bounded("safety.max_session_s", c.max_session_s, 10.0, 8 * 3600.0);
  return c;
}

DaemonConfig load_daemon_config(const std::filesystem::path& path) {
  return parse_daemon_config(read_file(path), path.string());
}

canopen::BusDescription load_bus_description(const std::filesystem::path& path) {
  return load_daemon_config(path).bus;
}

namespace {

/// The [device] rate_hz line of the default configuration, from the loop rate's one
/// definition (loop_rate.hpp).
std::string loop_rate_line() {
  std::string line = "rate_hz = " + std::to_string(static_cast<int>(daemon::kDefaultLoopRateHz));
  line.resize(30, ' ');
  return line + "# control loop, " + daemon::loop_rate_range() + "\n";
}

}  // namespace

std::string default_daemon_config_toml() {
  return R"(# ankled configuration. Units are in the key names.

[server]
listen = "127.0.0.1:8080"     # HOST:PORT of the HTTP/WebSocket endpoint
data_dir = ""                 # "": $XDG_STATE_HOME/ankled (or ~/.local/state/ankled)
web_dir = ""                  # "": the shipped tablet UI (share/ankled/web when installed)
token_lifetime_s = 43200      # API tokens expire after 12 h
allowed_origins = []          # WebSocket and e-stop origins besides the page's own
max_connections = 128
reserved_connections = 16     # beyond the limits: only the e-stop and /health
max_connections_per_address = 32
header_timeout_s = 5          # accept to the last header byte of the first request
idle_timeout_s = 30           # between requests on a keep-alive connection
io_threads = 1                # threads that read, parse and write (the e-stop runs there): one
                              # serves 50k GET /device a second; two only pay off with many TLS
                              # clients and cores to spare (on 2 cores they halve it)
heavy_workers = 2             # threads for previews, plan checks, CSV exports, metrics
heavy_queue = 4               # heavy requests waiting beyond those; more: 503
tls_cert_file = ""            # PEM certificate chain; with tls_key_file: HTTPS/WSS only
tls_key_file = ""             # PEM private key (keep it readable by ankled only)

[device]
id = ""                       # "": ankle-<host name>; names the device on DDS
can = ""                      # "": the built-in simulated device; "socketcan:can0" for hardware
)" + loop_rate_line() +
         R"(sim_seed = 1                  # simulator noise seed
# [device.sim_patient_end_deg]  # the simulated patient's passive range per direction
# plantarflexion = 20.0       # (default: 1° inside the device's ROM), 1..90
# [device.sim_patient]        # the simulated patient's effort (docs/training-modes.md)
# drive_stiffness_n_mm = 400  # the drives' position loop (default: 400 with an effort, else rigid)
# max_leg_force_n = 280       # the effort is delivered up to this leg force
# rest_s = 0.0                # relaxed this long at each session's start (its zero), 0..60 s
# [device.sim_patient.plantarflexion_dorsiflexion]  # or inversion_eversion, adduction_abduction
# kind = "contractions"       # none, constant, ramp, sinusoid, contractions, bursts
# torque_nm = 20.0            # -150..150 N·m; on_s, off_s, rise_s, per_direction, start_s,
                              # fatigue_per_s, frequency_hz, bursts_per_s, seed as the kinds need
master_heartbeat_consumer_ms = 150  # the nodes stop by themselves this long after the master's
                              # last heartbeat (it sends one every 50 ms), 100..2000

[loop]
sched_fifo = true             # try SCHED_FIFO (reported, not fatal, when not permitted)
priority = 80
lock_memory = true            # the loop's code, heap and stack locked in RAM
cpu = -1                      # pin the loop to this CPU (-1: any); keep it off the network's
cpu_wakeup_latency_us = 0     # PM QoS: no idle state slower to leave (-1: leave it to the OS)

[dds]                         # topics for hospital systems (docs/dds.md)
enabled = true
domain_id = 0
profile_file = ""             # "": the shipped idl/ankle_dds_profiles.xml
participant_profile = ""      # "": ankle_loopback on the simulated device, else ankle_network
                              # (with security: ankle_secure_loopback, ankle_secure_network)
security = ""                 # DDS Security: the device's directory made by
                              # scripts/dds-security-init.sh (DIR/device); "": plain DDS

[safety]                      # device limits (docs/safety.md); a patient's can only lower them
force_n = 300.0
fluctuation_std_n = 30.0      # over a 50 ms window
force_rate_n_s = 3000.0
reversal_n = 200.0
tracking_error_mm = 3.0
angular_speed_deg_s = 30.0
angular_accel_deg_s2 = 60.0
deadman_s = 2.0
feedback_timeout_ms = 10.0
force_missing_ms = 0.0        # a load cell silent 3 cycles (6 ms at 500 Hz) and this long stops the device
stuck_effort_n = 30.0         # a load cell unchanged while its drive's effort moves this far is stuck
plan_margin_deg = 0.5         # a plan must stay this far inside every ROM limit
max_session_s = 7200.0        # longest plan a session (or a preview) may have

)" + default_geometry_toml() +
         default_bus_toml();
}

std::string default_geometry_toml() {
  return R"(# Mechanism geometry (docs/kinematics.md). Millimetres and degrees.
[geometry]
base_radius_mm = 200.0        # R: base joints A_i = R[cos a_i, sin a_i, 0], a_i = (i-1)*120 deg
platform_radius_mm = 160.0    # r: platform joints B_i = r[cos(a_i+phi), sin(a_i+phi), 0]
platform_twist_deg = -60.0    # phi
s_joint_height_mm = 353.0     # H: S-joint centre P = (0, 0, H)
ankle_center_mm = [0.0, -45.0, 75.0]   # virtual ankle centre in the platform frame
# base_joints_mm / platform_joints_mm = [[x, y, z], [x, y, z], [x, y, z]] override the circles.

[limits]
stroke_min_mm = -100.0        # actuator displacement from home
stroke_max_mm = 100.0

[limits.rom_deg]              # device ROM; a patient's limits can only narrow these
plantarflexion = 28.0
dorsiflexion = 28.0
inversion = 20.0
eversion = 15.0
adduction = 30.0
abduction = 35.0
)";
}

}  // namespace ankle::config
