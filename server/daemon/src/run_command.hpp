// `ankled run`: one headless session on the device (the simulated one by default), for
// commissioning and automated checks. Prints a JSON summary; exit 0 when the session
// completed, 3 when safety ended it, 2 on bad input.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "ankle/cli/plan_args.hpp"
#include "ankle/config/daemon_config.hpp"
#include "ankle/device/loop_rate.hpp"

namespace ankle::daemon {

struct RunOptions {
  cli::PlanArgs plan;
  std::string can_uri;  ///< empty: simulated device
  bool sim = false;     ///< explicit --sim (the default without --can)
  std::uint64_t seed = 1;
  bool fast = false;
  std::vector<std::string> injects;
  std::string can_log, telemetry_csv, geometry_path;
  std::string bus_config;  ///< a configuration file whose [[bus.node]] tables describe the bus
  double rate_hz = kDefaultLoopRateHz;
  double feedback_timeout_ms = 0.0;  ///< 0: the device default (SafetyLimits)
  double force_missing_ms = 0.0;     ///< 0: the load cells' 3 cycles alone (SafetyLimits)
  int master_heartbeat_consumer_ms = 150;
  double timeout_s = 0.0;   ///< 0: the plan's duration plus margins
  std::string patient;      ///< pseudonymous id for the DDS reports
  config::DdsSettings dds;  ///< --no-dds, --dds-*, --device-id

  void add_to(CLI::App& app);
};

inline constexpr int kExitCompleted = 0;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitSafety = 3;

/// Runs the session and prints the summary to stdout; returns the exit code.
int run_session(const RunOptions& options);

}  // namespace ankle::daemon
