// The device's status as the API gives it: GET /device, the WebSocket's snapshot and, for a
// device refused at boot, /health's refusal (docs/openapi.json `Device`, `BootRefusal`).
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/service/boot_refusal.hpp"
#include "ankle/service/device_status.hpp"

namespace ankle::daemon::routes {

/// `nodes`: the status's nodes as nodes_json() made them, when the caller keeps them (they
/// never change after the boot); null: made here.
[[nodiscard]] nlohmann::json device_json(const DeviceStatus& status,
                                         const nlohmann::json* nodes = nullptr);
/// GET /device's `nodes`: what each node reported at boot.
[[nodiscard]] nlohmann::json nodes_json(const DeviceStatus& status);
[[nodiscard]] nlohmann::json refusal_json(const BootRefusal& refusal);

}  // namespace ankle::daemon::routes
