#include "notifier.hpp"

namespace ankle::daemon {

int Notifier::subscribe(Listener listener) {
  const std::lock_guard lock(listeners_mutex_);
  const int id = next_listener_++;
  listeners_[id] = std::move(listener);
  return id;
}

void Notifier::unsubscribe(int id) {
  const std::lock_guard lock(listeners_mutex_);
  listeners_.erase(id);
}

void Notifier::publish(const std::vector<Notification>& notifications) {
  if (notifications.empty()) return;
  std::vector<Listener> targets;
  {
    // Copied: a listener may unsubscribe (a hub going away) while it is being called.
    const std::lock_guard lock(listeners_mutex_);
    for (const auto& [id, l] : listeners_)
      targets.push_back(l);
  }
  for (const Notification& n : notifications)
    for (const auto& l : targets)
      l(n);
}

}  // namespace ankle::daemon
