// What the daemon reports about the device beside the loop's telemetry: each node's identity
// as it answered at boot (GET /device `nodes`), and one log line per safety event, so that the
// journal names the hazard, the leg or node and the values as the API does; and a device the
// master refused at boot, as GET /device and /health report it.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/canopen/master.hpp"
#include "ankle/safety/supervisor.hpp"
#include "boot_refusal.hpp"

namespace ankle::daemon {

/// The booted master's nodes (drives, then the I/O node), as docs/openapi.json's `nodes`.
[[nodiscard]] nlohmann::json node_identities(const canopen::Master& master);

/// docs/openapi.json's `BootRefusal`.
[[nodiscard]] nlohmann::json refusal_json(const BootRefusal& refusal);
/// GET /device of a refused device: state "refused", the refusal, nothing measured (nulls),
/// nothing live.
[[nodiscard]] nlohmann::json refused_device_json(const BootRefusal& refusal, bool simulated);

/// `event=safety kind=… action=… leg=… node=… value=… limit=… unit=… cob_id=…`; the values
/// as the event's API notification gives them (mm, deg, N).
void log_safety_event(const canopen::Master& master, const safety::SafetyEvent& event,
                      const nlohmann::json& notification);

}  // namespace ankle::daemon
