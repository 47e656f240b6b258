// A simulated CANopen node: NMT state machine with boot-up, an SDO server (expedited and
// segmented), the heartbeat producer (0x1017), and PDOs packed and unpacked from its own
// mapping objects (0x1400/0x1600, 0x1800/0x1A00 ...), so a wrong mapping shows as on hardware.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/canopen/services.hpp"
#include "ankle/sim/object_dictionary.hpp"

namespace ankle::sim {

class SimNode {
 public:
  SimNode(std::uint8_t id, std::uint32_t device_type, std::string name);
  virtual ~SimNode() = default;

  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] canopen::NmtState nmt_state() const noexcept { return nmt_; }
  ObjectDictionary& od() noexcept { return od_; }

  /// Power-on or reset node: defaults restored, boot-up sent, pre-operational.
  void power_on(std::vector<can::Frame>& out);
  /// A frame from the bus; answers go to `out`.
  void handle(const can::Frame& frame, std::vector<can::Frame>& out);
  /// Heartbeats due by `now_s`.
  void advance_to(double now_s, std::vector<can::Frame>& out);

  bool silent = false;  ///< heartbeat-loss: sends nothing at all

 protected:
  /// Subclasses add their application objects here (called at power-on).
  virtual void add_objects() = 0;
  /// A SYNC in operational: transmit TPDOs (`emit_tpdos`) and advance the application.
  virtual void on_sync(std::vector<can::Frame>& out) = 0;
  /// After an RPDO was unpacked into the dictionary.
  virtual void on_rpdo(int /*pdo*/) {}
  void emit_tpdos(std::vector<can::Frame>& out);
  void add_pdo_objects(int rpdos, int tpdos);

 private:
  void handle_sdo(const can::Frame& frame, std::vector<can::Frame>& out);
  bool pack_tpdo(int pdo, can::Frame& frame);
  void unpack_rpdo(int pdo, const can::Frame& frame);

  std::uint8_t id_;
  std::uint32_t device_type_;
  std::string name_;  ///< 0x1008 device name
  ObjectDictionary od_;
  canopen::NmtState nmt_ = canopen::NmtState::boot_up;
  double next_heartbeat_s_ = 0.0;
  double now_s_ = 0.0;
  // Segmented SDO transfer in progress.
  struct Transfer {
    bool active = false, upload = false, toggle = false;
    ObjectAddress address;
    std::uint32_t size = 0;
    std::vector<std::uint8_t> buffer;
    std::size_t offset = 0;
  } transfer_;
};

}  // namespace ankle::sim
