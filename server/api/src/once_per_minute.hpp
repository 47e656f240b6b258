// The e-stop's refusals recorded once per address and minute (device_routes.cpp), the state of
// the device component.
#pragma once

#include <chrono>
#include <cstddef>
#include <map>
#include <mutex>
#include <string>

namespace ankle::daemon::routes {

/// Which refusals are recorded: one per address and minute, so that a page that sends the
/// e-stop over and over fills neither the audit table nor the log. Never waits (the e-stop
/// runs on an I/O thread): when another I/O thread holds it, the refusal goes unrecorded.
class OncePerMinute {
 public:
  bool first(const std::string& address, std::chrono::steady_clock::time_point now) {
    constexpr std::size_t max_addresses = 4096;
    const std::unique_lock lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) return false;
    if (last_.size() >= max_addresses && !last_.contains(address)) {
      std::erase_if(last_, [&](const auto& kv) { return now - kv.second >= kMinute; });
      if (last_.size() >= max_addresses) last_.clear();
    }
    const auto [it, added] = last_.try_emplace(address, now);
    if (!added && now - it->second < kMinute) return false;
    it->second = now;
    return true;
  }

 private:
  static constexpr std::chrono::minutes kMinute{1};
  std::mutex mutex_;
  std::map<std::string, std::chrono::steady_clock::time_point> last_;
};

}  // namespace ankle::daemon::routes
