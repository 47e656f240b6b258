// Worst-case CAN bus load of a periodic frame set (docs/can.md): bit-stuffed worst-case frame
// lengths, so a configuration that fits here fits on the wire. The daemon refuses a
// configuration above 80 %.
#pragma once

#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace ankle::can {

/// Worst-case length in bits of a classic data frame with `dlc` bytes, stuff bits and
/// inter-frame space included: 8n + 47 + ⌊(34 + 8n − 1)/4⌋ (standard id), or
/// 8n + 67 + ⌊(54 + 8n − 1)/4⌋ (extended id). 6 bytes: 115, 8 bytes: 135, SYNC: 55.
[[nodiscard]] int worst_case_frame_bits(int dlc, bool extended = false) noexcept;

struct PeriodicFrame {
  std::string name;  ///< e.g. "RPDO1 node 1"
  int dlc = 0;
  double rate_hz = 0.0;
};

struct BusLoad {
  double bits_per_second = 0.0;
  double fraction = 0.0;  ///< of the bit rate
};

[[nodiscard]] BusLoad worst_case_bus_load(std::span<const PeriodicFrame> frames,
                                          double bitrate_bps);

/// The PDO set of docs/can.md: SYNC, per drive RPDO1 (6 bytes), TPDO1 (6), TPDO2 (6), the I/O
/// node's RPDO1 and TPDO1 (1 byte each), all every cycle, and every node's heartbeat.
[[nodiscard]] std::vector<PeriodicFrame> cia402_csp_frame_set(int drives, bool io_node,
                                                              double cycle_hz,
                                                              double heartbeat_hz = 10.0);

class BusLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws BusLoadError saying the load, the limit and the largest contributors when the
/// worst-case load exceeds `max_fraction`.
void require_bus_load_within(std::span<const PeriodicFrame> frames, double bitrate_bps,
                             double max_fraction = 0.8);

}  // namespace ankle::can
