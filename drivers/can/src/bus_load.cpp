#include "ankle/can/bus_load.hpp"

#include <algorithm>
#include <cstdio>

namespace ankle::can {

int worst_case_frame_bits(int dlc, bool extended) noexcept {
  const int n = std::clamp(dlc, 0, 8);
  if (extended) return 8 * n + 67 + (54 + 8 * n - 1) / 4;
  return 8 * n + 47 + (34 + 8 * n - 1) / 4;
}

BusLoad worst_case_bus_load(std::span<const PeriodicFrame> frames, double bitrate_bps) {
  if (!(bitrate_bps > 0.0)) throw std::invalid_argument("bitrate: must be positive");
  BusLoad load;
  for (const PeriodicFrame& f : frames)
    load.bits_per_second += worst_case_frame_bits(f.dlc) * f.rate_hz;
  load.fraction = load.bits_per_second / bitrate_bps;
  return load;
}

std::vector<PeriodicFrame> cia402_csp_frame_set(int drives, bool io_node, double cycle_hz,
                                                double heartbeat_hz) {
  std::vector<PeriodicFrame> frames;
  frames.push_back({"SYNC", 0, cycle_hz});
  for (int node = 1; node <= drives; ++node) {
    const std::string n = " node " + std::to_string(node);
    frames.push_back({"RPDO1" + n, 6, cycle_hz});  // controlword + target position
    frames.push_back({"TPDO1" + n, 6, cycle_hz});  // statusword + position actual
    frames.push_back({"TPDO2" + n, 6, cycle_hz});  // force + velocity actual
    frames.push_back({"heartbeat" + n, 1, heartbeat_hz});
  }
  if (io_node) {
    frames.push_back({"RPDO1 I/O", 1, cycle_hz});
    frames.push_back({"TPDO1 I/O", 1, cycle_hz});
    frames.push_back({"heartbeat I/O", 1, heartbeat_hz});
  }
  return frames;
}

void require_bus_load_within(std::span<const PeriodicFrame> frames, double bitrate_bps,
                             double max_fraction) {
  const BusLoad load = worst_case_bus_load(frames, bitrate_bps);
  if (load.fraction <= max_fraction) return;
  char text[160];
  std::snprintf(
      text, sizeof text,
      "worst-case bus load %.1f %% exceeds the %.0f %% limit at %.0f kbit/s (%zu periodic "
      "frames); lower the cycle rate or move objects to event-driven PDOs",
      100 * load.fraction, 100 * max_fraction, bitrate_bps / 1000, frames.size());
  throw BusLoadError(text);
}

}  // namespace ankle::can
