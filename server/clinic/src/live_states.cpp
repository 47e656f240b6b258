// A robot's heartbeats to its online/offline state (live_states.hpp).
#include "live_states.hpp"

namespace ankle::clinic {

void LiveStates::seed(std::int64_t device, Clock::time_point last_heartbeat,
                      Clock::time_point now) {
  robots_[device] = Robot{.last_heartbeat = last_heartbeat,
                          .written = last_heartbeat,
                          .silent_from = now,
                          .offline = false};
}

bool LiveStates::heartbeat(std::int64_t device, Clock::time_point arrival) {
  const auto [it, first] = robots_.try_emplace(device);
  Robot& robot = it->second;
  // A heartbeat written late (the queue held it) never moves the robot back in time.
  if (!first && arrival < robot.last_heartbeat) return false;
  robot.last_heartbeat = arrival;
  robot.silent_from = arrival;
  const bool due = first || robot.offline || arrival - robot.written >= kWriteInterval;
  robot.offline = false;
  if (due) robot.written = arrival;
  return due;
}

std::vector<LiveStates::LastHeartbeat> LiveStates::gone_silent(Clock::time_point now) {
  std::vector<LastHeartbeat> silent;
  for (auto& [device, robot] : robots_) {
    if (robot.offline || now - robot.silent_from <= offline_after_) continue;
    robot.offline = true;
    silent.push_back({device, robot.last_heartbeat});
  }
  return silent;
}

std::vector<LiveStates::LastHeartbeat> LiveStates::unwritten() const {
  std::vector<LastHeartbeat> online;
  for (const auto& [device, robot] : robots_)
    if (!robot.offline && robot.last_heartbeat > robot.written)
      online.push_back({device, robot.last_heartbeat});
  return online;
}

}  // namespace ankle::clinic
