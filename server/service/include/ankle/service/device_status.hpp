// What the device service reports about the device, as values: its status (what GET /device
// and the WebSocket snapshot show, built into JSON by the API) and its counters (what /metrics
// shows). No JSON here: the API makes it.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ankle/canopen/master.hpp"
#include "ankle/control/control_loop.hpp"
#include "ankle/session/session_monitor.hpp"

namespace ankle::daemon {

struct BootRefusal;

/// The session the loop runs, as GET /device shows it.
struct ActiveSession {
  session::SessionInfo info;  ///< who, and the plan or assessment (shared, not copied)
  bool started = false;       ///< the loop acknowledged its start
  double started_t_s = -1.0;  ///< loop time of that acknowledgement
  control::SessionState state = control::SessionState::ready;  ///< as of the latest sample
  int repetitions_done = 0;
  std::vector<core::DirectionResult> assessment_results;  ///< an assessment's, so far
};

struct DeviceStatus {
  /// Bumped whenever anything below may have changed: a status with the same version as a
  /// body built from an earlier one shows the same (DeviceService::status_version()).
  std::uint64_t version = 0;
  double built_s = 0.0;  ///< loop time it was taken at
  bool simulated = true;
  /// The boot's refusal (it lives as long as the service); null when the device booted. A
  /// refused device has no sample, no nodes and no session.
  const BootRefusal* refusal = nullptr;
  std::optional<control::TelemetrySample> sample;  ///< the latest; none before the first
  bool live = false;                               ///< the latest sample is younger than 0.5 s
  /// What the nodes reported at boot: the drives, then the I/O node.
  std::shared_ptr<const std::vector<canopen::NodeIdentity>> nodes;
  std::optional<ActiveSession> session;
};

/// The loop's, the bus's and the service's counters.
struct DeviceMetrics {
  bool refused = false;  ///< refused at boot: nothing else below is counted
  control::LoopStats loop;
  bool sched_fifo = false;
  std::uint64_t can_frames_received = 0, can_transport_errors = 0, telemetry_dropped = 0;
  double bus_load = 0.0;
  std::uint64_t sessions_started = 0;
  bool session_active = false;
  std::uint64_t store_failures = 0;
};

}  // namespace ankle::daemon
