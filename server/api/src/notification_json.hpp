// The WebSocket's JSON of the device's notifications (docs/ws-schema.json: the `telemetry`,
// `session` and `safety` notifications' params): the one place their typed values
// (ankle/session/notification.hpp) become JSON.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/session/notification.hpp"

namespace ankle::daemon::routes {

/// The params of `notification`'s JSON-RPC notification (its method is
/// session::topic_of(notification)), without the per-client "seq".
[[nodiscard]] nlohmann::json notification_params(const session::Notification& notification);

}  // namespace ankle::daemon::routes
