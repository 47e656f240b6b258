// A simulated CANopen node: NMT state machine with boot-up, an SDO server (expedited and
// segmented), the heartbeat producer (0x1017), and PDOs packed and unpacked from its own
// mapping objects (0x1400/0x1600, 0x1800/0x1A00 ...), so a wrong mapping shows as on hardware.
// It also watches its master as CiA 301 says (docs/can.md): a heartbeat consumer (0x1016) that
// arms on the master's first heartbeat and, when the consumer time passes without one, raises
// a communication error: error register bit 4, EMCY 0x8130 in the error history (0x1003), the
// device's own reaction (a subclass's), and the NMT change 0x1029:01 asks for.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/canopen/services.hpp"
#include "ankle/sim/object_dictionary.hpp"

namespace ankle::sim {

/// One thing a node did on its own (docs/can.md: `ankle-sim` prints one line per reaction).
struct SimReaction {
  double t_s = 0.0;  ///< device time
  std::uint8_t node = 0;
  std::string what;
};
using ReactionSink = std::function<void(const SimReaction&)>;

/// An SDO download the node refuses with `abort_code` (a device without that object, or with
/// a narrower range), for tests of the boot's refusal path.
struct RefusedWrite {
  std::uint8_t node = 0;
  ObjectAddress address;
  std::uint32_t abort_code = static_cast<std::uint32_t>(canopen::SdoAbort::no_object);
};

class SimNode {
 public:
  SimNode(std::uint8_t id, std::uint32_t device_type, std::string name);
  virtual ~SimNode() = default;

  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] canopen::NmtState nmt_state() const noexcept { return nmt_; }
  ObjectDictionary& od() noexcept { return od_; }
  [[nodiscard]] const ObjectDictionary& od() const noexcept { return od_; }

  /// Power-on or reset node: defaults restored, boot-up sent, pre-operational.
  void power_on(std::vector<can::Frame>& out);
  /// A frame from the bus; answers go to `out`.
  void handle(const can::Frame& frame, std::vector<can::Frame>& out);
  /// Heartbeats due by `now_s`, and the watch on the master's heartbeat.
  void advance_to(double now_s, std::vector<can::Frame>& out);
  /// Sets the node's clock without running its timers: frames handled next were received
  /// at `now_s`.
  void set_clock(double now_s) noexcept { now_s_ = now_s; }

  void set_reaction_sink(ReactionSink sink) { sink_ = std::move(sink); }
  void refuse_write(const RefusedWrite& r) { refused_.push_back(r); }
  /// True while the master's heartbeat is watched (armed by its first one after 0x1016 was
  /// set, disarmed by a time-out until the next one).
  [[nodiscard]] bool watching_master() const noexcept { return watching_; }

  bool silent = false;  ///< heartbeat-loss: sends nothing at all

 protected:
  /// Subclasses add their application objects here (called at power-on).
  virtual void add_objects() = 0;
  /// A SYNC in operational: transmit TPDOs (`emit_tpdos`) and advance the application.
  virtual void on_sync(std::vector<can::Frame>& out) = 0;
  /// After an RPDO was unpacked into the dictionary.
  virtual void on_rpdo(int /*pdo*/) {}
  /// After an SDO download was written into the dictionary: what takes effect at once.
  virtual void on_sdo_download(ObjectAddress /*address*/) {}
  /// The master is gone (its heartbeat timed out): the device's own reaction. Returns the
  /// five manufacturer-specific bytes of the EMCY that reports it (what the device did).
  virtual std::array<std::uint8_t, 5> on_master_lost() { return {}; }
  void emit_tpdos(std::vector<can::Frame>& out);
  void add_pdo_objects(int rpdos, int tpdos);
  /// Sets `register_bits` in 0x1001, logs `code` in 0x1003 and sends the EMCY (not when
  /// silent or stopped).
  void raise_error(std::vector<can::Frame>& out, std::uint16_t code, std::uint8_t register_bits,
                   const std::array<std::uint8_t, 5>& manufacturer);
  /// Clears `register_bits`; once no error is left, the EMCY "error reset" (0x0000).
  void clear_error(std::vector<can::Frame>& out, std::uint8_t register_bits);
  void report(std::string what) const;
  [[nodiscard]] double now_s() const noexcept { return now_s_; }

 private:
  void handle_sdo(const can::Frame& frame, std::vector<can::Frame>& out);
  bool pack_tpdo(int pdo, can::Frame& frame);
  void unpack_rpdo(int pdo, const can::Frame& frame);
  void watch_master(const can::Frame& frame, std::vector<can::Frame>& out);
  void master_lost(std::vector<can::Frame>& out);

  static constexpr std::uint8_t kHistoryDepth = 4;  ///< entries of 0x1003
  std::uint8_t id_;
  std::uint32_t device_type_;
  std::string name_;  ///< 0x1008 device name
  ObjectDictionary od_;
  canopen::NmtState nmt_ = canopen::NmtState::boot_up;
  double next_heartbeat_s_ = 0.0;
  double now_s_ = 0.0;
  bool watching_ = false;
  double master_heard_s_ = 0.0;
  ReactionSink sink_;
  std::vector<RefusedWrite> refused_;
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
