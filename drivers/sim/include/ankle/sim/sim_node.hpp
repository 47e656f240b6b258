// A simulated CANopen node as CiA 301 describes one (docs/can.md, "The simulated nodes"): NMT
// state machine with boot-up, an SDO server (expedited and segmented) that checks what it is
// given as a device does, the heartbeat producer (0x1017), EMCY (0x1014) and SYNC (0x1005)
// COB-IDs, and four RPDOs and four TPDOs with their communication and mapping records
// (0x1400/0x1600, 0x1800/0x1A00 ...): predefined-connection-set COB-IDs, synchronous and
// event-driven transmission, inhibit time and event timer, and the CiA 301 rules for changing
// a mapping, so a wrong mapping or a wrong order shows as on hardware.
// It also watches its master as CiA 301 says: a heartbeat consumer (0x1016) that arms on the
// master's first heartbeat and, when the consumer time passes without one, raises a
// communication error: error register bit 4, EMCY 0x8130 in the error history (0x1003), the
// device's own reaction (a subclass's), and the NMT change 0x1029:01 asks for.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <system_error>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/canopen/eds.hpp"
#include "ankle/canopen/services.hpp"
#include "ankle/sim/object_dictionary.hpp"
#include "ankle/sim/quirks.hpp"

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

/// CiA 301 abort codes of the PDO rules that canopen::SdoAbort does not name.
namespace pdo_abort {
inline constexpr std::uint32_t kTooLong = 0x06040042;  ///< mapping exceeds the PDO's 64 bits
/// A mapping changed while the PDO is valid, or an entry while sub-index 0 is not 0
/// (docs/can.md says why this code).
inline constexpr std::uint32_t kParameterIncompatible = 0x06040043;
}  // namespace pdo_abort

inline constexpr int kPdoCount = 4;  ///< RPDOs and TPDOs each

class SimNode {
 public:
  /// A node whose dictionary is `eds` (which must outlive it) with its defaults on node `id`.
  SimNode(std::uint8_t id, const canopen::Eds& eds);
  virtual ~SimNode() = default;

  [[nodiscard]] std::uint8_t id() const noexcept { return id_; }
  [[nodiscard]] canopen::NmtState nmt_state() const noexcept { return nmt_; }
  ObjectDictionary& od() noexcept { return od_; }
  [[nodiscard]] const ObjectDictionary& od() const noexcept { return od_; }

  /// Power-on or reset node: defaults restored, boot-up sent, pre-operational.
  void power_on(std::vector<can::Frame>& out);
  /// A frame from the bus; answers go to `out`.
  void handle(const can::Frame& frame, std::vector<can::Frame>& out);
  /// Heartbeats, event-driven TPDOs and the watch on the master's heartbeat due by `now_s`.
  void advance_to(double now_s, std::vector<can::Frame>& out);
  /// Sets the node's clock without running its timers: frames handled next were received
  /// at `now_s`.
  void set_clock(double now_s) noexcept { now_s_ = now_s; }
  /// Whether `frame` is a SYNC for this node (its 0x1005 COB-ID).
  [[nodiscard]] bool is_sync(const can::Frame& frame) const noexcept;

  void set_reaction_sink(ReactionSink sink) { sink_ = std::move(sink); }
  void refuse_write(const RefusedWrite& r) { refused_.push_back(r); }
  /// How this node departs from the standard (none by default); applies from the next power-on.
  void set_quirks(const NodeQuirks& quirks) { quirks_ = quirks; }
  /// The identity 0x1018:01–03 reports instead of its EDS's (another product simulated, as a
  /// bus description names it); applies from the next power-on.
  void set_identity(const SimIdentity& identity) { identity_ = identity; }
  /// True while the master's heartbeat is watched (armed by its first one after 0x1016 was
  /// set, disarmed by a time-out until the next one).
  [[nodiscard]] bool watching_master() const noexcept { return watching_; }

  bool silent = false;  ///< heartbeat-loss: sends nothing at all

 protected:
  /// Power-on, after the dictionary was loaded from the EDS: the subclass sets what its own
  /// parameters or quirks change and starts its application.
  virtual void add_objects() = 0;
  /// A SYNC in operational: the subclass sends the synchronous TPDOs (`emit_sync_tpdos`),
  /// takes the synchronous RPDOs (`take_sync_rpdos`) and advances its application.
  virtual void on_sync(std::vector<can::Frame>& out) = 0;
  /// Value checks of the subclass's own objects before an SDO download is taken: an abort
  /// (e.g. value_range) or none.
  [[nodiscard]] virtual std::error_code check_download(ObjectAddress /*a*/,
                                                       std::span<const std::uint8_t> /*data*/) {
    return {};
  }
  /// An object was written, by SDO or by an RPDO: the application reacts (a controlword, a
  /// mode).
  virtual void on_written(ObjectAddress /*a*/, std::vector<can::Frame>& /*out*/) {}
  /// The master is gone (its heartbeat timed out): the device's own reaction. Returns the
  /// five manufacturer-specific bytes of the EMCY that reports it (what the device did).
  virtual std::array<std::uint8_t, 5> on_master_lost() { return {}; }

  /// The TPDOs of synchronous transmission types due at this SYNC.
  void emit_sync_tpdos(std::vector<can::Frame>& out);
  /// The synchronous RPDOs received since the last SYNC take effect now.
  void take_sync_rpdos(std::vector<can::Frame>& out);
  /// Sets `register_bits` in 0x1001, logs `code` in 0x1003 and sends the EMCY (not when
  /// silent or stopped, or when 0x1014 says the EMCY is not valid).
  void raise_error(std::vector<can::Frame>& out, std::uint16_t code, std::uint8_t register_bits,
                   const std::array<std::uint8_t, 5>& manufacturer);
  /// Clears `register_bits`; once no error is left, the EMCY "error reset" (0x0000).
  void clear_error(std::vector<can::Frame>& out, std::uint8_t register_bits);
  void report(std::string what) const;
  [[nodiscard]] double now_s() const noexcept { return now_s_; }
  [[nodiscard]] const NodeQuirks& quirks() const noexcept { return quirks_; }

 private:
  // SDO server (sim_sdo.cpp).
  void handle_sdo(const can::Frame& frame, std::vector<can::Frame>& out);
  [[nodiscard]] std::error_code download(ObjectAddress a, std::span<const std::uint8_t> data,
                                         std::vector<can::Frame>& out);
  [[nodiscard]] std::error_code upload(ObjectAddress a, std::vector<std::uint8_t>& value) const;
  [[nodiscard]] std::error_code check_communication_object(ObjectAddress a,
                                                           std::span<const std::uint8_t> data);
  [[nodiscard]] bool missing(std::uint16_t index) const noexcept;
  // PDOs (sim_pdo.cpp).
  [[nodiscard]] std::error_code check_pdo_download(ObjectAddress a,
                                                   std::span<const std::uint8_t> data) const;
  [[nodiscard]] bool pack_tpdo(int pdo, can::Frame& frame) const;
  void send_tpdo(int pdo, const can::Frame& frame, std::vector<can::Frame>& out);
  void event_tpdos(std::vector<can::Frame>& out);
  void receive_rpdo(int pdo, const can::Frame& frame, std::vector<can::Frame>& out);
  void unpack_rpdo(int pdo, const can::Frame& frame, std::vector<can::Frame>& out);
  void pdo_written(ObjectAddress a);
  // The master's heartbeat.
  void watch_master(const can::Frame& frame, std::vector<can::Frame>& out);
  void master_lost(std::vector<can::Frame>& out);
  [[nodiscard]] can::Frame emcy(const canopen::Emcy& e) const noexcept;

  static constexpr std::uint8_t kHistoryDepth = 4;  ///< entries of 0x1003
  std::uint8_t id_;
  const canopen::Eds& eds_;  ///< the node's dictionary and its defaults
  ObjectDictionary od_;
  canopen::NmtState nmt_ = canopen::NmtState::boot_up;
  double next_heartbeat_s_ = 0.0;
  double now_s_ = 0.0;
  bool watching_ = false;
  double master_heard_s_ = 0.0;
  ReactionSink sink_;
  std::vector<RefusedWrite> refused_;
  NodeQuirks quirks_;
  std::optional<SimIdentity> identity_;
  // Transmission state of each TPDO, reset when its communication record is written.
  struct Tpdo {
    int syncs = 0;              ///< SYNCs since it last went out (synchronous types)
    double last_sent_s = -1e9;  ///< for the inhibit time and the event timer
    bool sent = false;          ///< whether it went out since it became valid
    can::Frame last;            ///< what it carried then (change detection)
  };
  std::array<Tpdo, kPdoCount> tpdo_{};
  // Synchronous RPDOs wait for the next SYNC; a wrong length is reported once.
  struct Rpdo {
    bool pending = false;
    can::Frame frame;
    bool length_error = false;
  };
  std::array<Rpdo, kPdoCount> rpdo_{};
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
