// The device's notifications (typed values, ankle/session/notification.hpp: the WebSocket hub
// makes their JSON, DDS their IDL samples) to its subscribers: what the hub finds
// while it holds its lock is queued here, and published once it has let go, so that a
// subscriber may call back into the device (GET /device's snapshot) and a slow one never holds
// up the loop's rings. Subscribers are called from the hub thread and must not block.
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <utility>
#include <vector>

#include "ankle/session/notification.hpp"

namespace ankle::daemon {

class Notifier {
 public:
  using Listener = std::function<void(const session::Notification& notification)>;
  using Notification = session::Notification;

  int subscribe(Listener listener);
  void unsubscribe(int id);

  /// Queues a notification; the caller serialises (the hub's lock).
  void post(Notification notification) { pending_.push_back(std::move(notification)); }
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
