// The device's notifications to its subscribers (the WebSocket hub, DDS): what the hub finds
// while it holds its lock is queued here, and published once it has let go, so that a
// subscriber may call back into the device (GET /device's snapshot) and a slow one never holds
// up the loop's rings. Subscribers are called from the hub thread and must not block.
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace ankle::daemon {

class Notifier {
 public:
  using Listener = std::function<void(const std::string& topic, const nlohmann::json& params)>;
  using Notification = std::pair<std::string, nlohmann::json>;

  int subscribe(Listener listener);
  void unsubscribe(int id);

  /// Queues a notification; the caller serialises (the hub's lock).
  void post(std::string topic, nlohmann::json params) {
    pending_.emplace_back(std::move(topic), std::move(params));
  }
  /// Everything queued since the last take; the caller serialises (the hub's lock).
  [[nodiscard]] std::vector<Notification> take() noexcept { return std::exchange(pending_, {}); }
  /// Hands `notifications` to every subscriber, in order; without the hub's lock.
  void publish(const std::vector<Notification>& notifications);

 private:
  std::vector<Notification> pending_;
  std::mutex listeners_mutex_;
  std::map<int, Listener> listeners_;
  int next_listener_ = 1;
};

}  // namespace ankle::daemon
