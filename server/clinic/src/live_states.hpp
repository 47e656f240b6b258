// Each robot's live state as the records service sees it (docs/clinic.md, "A robot that never
// comes back"): when its last heartbeat arrived, and whether it has been silent for longer than
// the configured timeout. Only the writer thread uses it. A robot's row says "offline since"
// the arrival of its last heartbeat; its last DeviceState and heartbeat state stay as they
// were, since nothing newer is known.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <vector>

namespace ankle::clinic {

class LiveStates {
 public:
  using Clock = std::chrono::system_clock;

  /// A heartbeat's arrival is written at most this often while the robot stays online.
  static constexpr std::chrono::seconds kWriteInterval{5};

  explicit LiveStates(std::chrono::milliseconds offline_after) : offline_after_(offline_after) {}

  /// A robot the database says is online, its last heartbeat at `last_heartbeat`: its timeout
  /// counts from `now` (this service's start), so that a robot that died while no service ran
  /// is found offline since that heartbeat.
  void seed(std::int64_t device, Clock::time_point last_heartbeat, Clock::time_point now);

  /// A heartbeat of `device` arrived at `arrival`. True when it is to be written now: the
  /// first, the first after the robot was offline, or kWriteInterval after the last written.
  [[nodiscard]] bool heartbeat(std::int64_t device, Clock::time_point arrival);

  /// A robot and the arrival of its last heartbeat.
  struct LastHeartbeat {
    std::int64_t device = 0;
    Clock::time_point last_heartbeat;
  };
  /// The robots silent for longer than the timeout at `now`, each said once until it beats
  /// again.
  [[nodiscard]] std::vector<LastHeartbeat> gone_silent(Clock::time_point now);
  /// The online robots whose last heartbeat is newer than the one written.
  [[nodiscard]] std::vector<LastHeartbeat> unwritten() const;

 private:
  struct Robot {
    Clock::time_point last_heartbeat;
    Clock::time_point written;      ///< the arrival last written to the database
    Clock::time_point silent_from;  ///< the timeout counts from here
    bool offline = false;
  };
  std::chrono::milliseconds offline_after_;
  std::map<std::int64_t, Robot> robots_;
};

}  // namespace ankle::clinic
