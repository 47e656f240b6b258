// GET /device's body, serialised at most once per change of what it shows (a drain of the
// loop's rings, a session followed or forgotten: DeviceService::status_version()), so that the
// I/O threads can answer GET /device with it without waiting (Api::answer_at_once).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "ankle/service/device_service.hpp"

namespace ankle::daemon::routes {

class DeviceBodyCache {
 public:
  explicit DeviceBodyCache(const DeviceService& device);

  /// The body of the device's status now, built (may wait for the hub's lock) and kept.
  [[nodiscard]] std::shared_ptr<const std::string> build() const;
  /// The body build() made last, if nothing it shows has changed since and it is at most
  /// `max_age_s` old ("live" is judged by its age); null otherwise. Never waits. A refused
  /// device's body never changes: it is always current.
  [[nodiscard]] std::shared_ptr<const std::string> current(double max_age_s) const noexcept;

 private:
  struct Body {
    std::uint64_t version = 0;
    double built_s = 0.0;
    std::string text;
  };
  const DeviceService& device_;
  const nlohmann::json nodes_;  ///< what the nodes reported at boot: made once
  mutable std::atomic<std::shared_ptr<const Body>> body_;
};

}  // namespace ankle::daemon::routes
