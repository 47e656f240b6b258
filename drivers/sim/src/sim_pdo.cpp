// SimNode's PDOs (CiA 301 §7.2.2, §7.5.2.35–38; docs/can.md, "The simulated nodes"): four RPDO
// and four TPDO records with the predefined connection set's COB-IDs, the rules for changing
// them, synchronous and event-driven transmission, and the node's quirks on TPDO2.
#include <algorithm>
#include <cstring>

#include "ankle/sim/sim_node.hpp"
#include "node_objects.hpp"

namespace ankle::sim {

using canopen::SdoAbort;

namespace {
using detail::kCobExtended;
using detail::kCobInvalid;
using detail::u32;
constexpr std::uint16_t kRpdoComm = 0x1400, kRpdoMap = 0x1600, kTpdoComm = 0x1800,
                        kTpdoMap = 0x1A00;
constexpr std::uint8_t kMaxEntries = 8;
constexpr int kMaxBits = 64;

/// Which PDO record an index is, if any.
struct Record {
  bool pdo = false, transmit = false, mapping = false;
  int number = 0;  ///< 0..3
  [[nodiscard]] std::uint16_t comm() const {
    return static_cast<std::uint16_t>((transmit ? kTpdoComm : kRpdoComm) + number);
  }
  [[nodiscard]] std::uint16_t map() const { return static_cast<std::uint16_t>(comm() + 0x200); }
};
Record record_of(std::uint16_t index) {
  for (const std::uint16_t base : {kRpdoComm, kRpdoMap, kTpdoComm, kTpdoMap})
    if (index >= base && index < base + kPdoCount)
      return {true, base >= kTpdoComm, base == kRpdoMap || base == kTpdoMap, index - base};
  return {};
}

ObjectAddress mapped_object(std::uint32_t entry) {
  return {static_cast<std::uint16_t>(entry >> 16), static_cast<std::uint8_t>(entry >> 8)};
}

/// CiA 301's restricted CAN-IDs (NMT, SDO, heartbeat and reserved ranges): no PDO may use one.
bool restricted(std::uint32_t can_id) {
  return can_id <= 0x07F || (can_id >= 0x101 && can_id <= 0x180) ||
         (can_id >= 0x581 && can_id <= 0x5FF) || (can_id >= 0x601 && can_id <= 0x67F) ||
         (can_id >= 0x6E0 && can_id <= 0x6FF) || can_id >= 0x701;
}
bool synchronous(std::uint8_t transmission_type) {
  return transmission_type <= 240;
}
bool same_data(const can::Frame& a, const can::Frame& b) {
  return a.dlc == b.dlc && std::equal(a.data.begin(), a.data.begin() + a.dlc, b.data.begin());
}
}  // namespace

std::error_code SimNode::check_pdo_download(ObjectAddress a,
                                            std::span<const std::uint8_t> data) const {
  const Record r = record_of(a.index);
  if (!r.pdo) return {};
  const std::uint32_t cob = od_.get<std::uint32_t>({r.comm(), 1});
  const bool valid = (cob & kCobInvalid) == 0;
  if (!r.mapping) {
    switch (a.subindex) {
      case 1: {
        const std::uint32_t next = u32(data);
        const bool next_valid = (next & kCobInvalid) == 0;
        if (next & kCobExtended) return SdoAbort::value_range;  // 11-bit identifiers only
        // The CAN-ID changes only while the PDO is not valid (CiA 301).
        if (valid && next_valid && (next & 0x7FF) != (cob & 0x7FF)) return SdoAbort::value_range;
        if (next_valid && restricted(next & 0x7FF)) return SdoAbort::value_range;
        return {};
      }
      case 2:  // 241..251 reserved; 252/253 (on RTR only) are not supported
        return synchronous(data[0]) || data[0] >= 254 ? std::error_code{} : SdoAbort::value_range;
      case 3:  // the inhibit time does not change while the PDO exists (CiA 301)
        return valid ? SdoAbort::value_range : std::error_code{};
      default:
        return {};
    }
  }
  // Mapping: the value first (the object and the length), then the state (CiA 301: the PDO
  // must be invalid, and for an entry sub-index 0 must be 0).
  auto mappable = [&](std::uint32_t entry) {
    const ObjectAddress o = mapped_object(entry);
    return !missing(o.index) &&
           od_.mappable_bits(o, r.transmit ? ObjectDictionary::Direction::transmit
                                           : ObjectDictionary::Direction::receive) ==
               static_cast<int>(entry & 0xFF);
  };
  if (a.subindex == 0) {
    const std::uint8_t count = data[0];
    if (count > kMaxEntries) return canopen::sdo_error(pdo_abort::kTooLong);
    int bits = 0;
    for (std::uint8_t s = 1; s <= count; ++s) {
      const std::uint32_t entry = od_.get<std::uint32_t>({r.map(), s});
      if (entry == 0) continue;
      if (!mappable(entry)) return SdoAbort::cannot_map;
      bits += static_cast<int>(entry & 0xFF);
    }
    if (bits > kMaxBits) return canopen::sdo_error(pdo_abort::kTooLong);
    return valid ? canopen::sdo_error(pdo_abort::kParameterIncompatible) : std::error_code{};
  }
  const std::uint32_t entry = u32(data);
  if (entry != 0 && !mappable(entry)) return SdoAbort::cannot_map;
  if (valid || od_.get<std::uint8_t>({r.map(), 0}) != 0)
    return canopen::sdo_error(pdo_abort::kParameterIncompatible);
  return {};
}

void SimNode::pdo_written(ObjectAddress a) {
  const Record r = record_of(a.index);
  if (!r.pdo || r.mapping) return;
  // A new COB-ID or transmission type starts the PDO afresh.
  if (r.transmit)
    tpdo_[static_cast<std::size_t>(r.number)] = {};
  else
    rpdo_[static_cast<std::size_t>(r.number)] = {};
}

bool SimNode::pack_tpdo(int pdo, can::Frame& frame) const {
  const Record r{true, true, false, pdo};
  const std::uint32_t cob = od_.get<std::uint32_t>({r.comm(), 1});
  if (cob & kCobInvalid) return false;
  const std::uint8_t count = od_.get<std::uint8_t>({r.map(), 0});
  frame = can::Frame{};
  frame.id = cob & 0x7FF;
  std::size_t offset = 0;
  for (std::uint8_t s = 1; s <= count; ++s) {
    const std::uint32_t entry = od_.get<std::uint32_t>({r.map(), s});
    const std::size_t bytes = (entry & 0xFF) / 8;
    const std::uint8_t* src = od_.data(mapped_object(entry));
    if (entry == 0) continue;
    if (src == nullptr || offset + bytes > 8) return false;
    std::memcpy(frame.data.data() + offset, src, bytes);
    offset += bytes;
  }
  frame.dlc = static_cast<std::uint8_t>(offset);
  return true;
}

void SimNode::send_tpdo(int pdo, const can::Frame& frame, std::vector<can::Frame>& out) {
  Tpdo& t = tpdo_[static_cast<std::size_t>(pdo)];
  t.sent = true;
  t.last = frame;
  t.last_sent_s = now_s_;
  if (silent) return;
  can::Frame f = frame;
  if (pdo == 1) {  // TPDO2, as quirks.hpp says
    if (quirks_.no_tpdo2) return;
    if (quirks_.tpdo2_stops_at_s >= 0.0 && now_s_ >= quirks_.tpdo2_stops_at_s) return;
    if (quirks_.tpdo2_bytes > 0) f.dlc = std::min<std::uint8_t>(quirks_.tpdo2_bytes, 8);
  }
  out.push_back(f);
}

void SimNode::emit_sync_tpdos(std::vector<can::Frame>& out) {
  can::Frame f;
  for (int pdo = 0; pdo < kPdoCount; ++pdo) {
    const Record r{true, true, false, pdo};
    const std::uint8_t type = od_.get<std::uint8_t>({r.comm(), 2});
    if (!synchronous(type) || !pack_tpdo(pdo, f)) continue;
    Tpdo& t = tpdo_[static_cast<std::size_t>(pdo)];
    if (type == 0) {  // acyclic synchronous: at the SYNC after its data changed
      if (t.sent && same_data(f, t.last)) continue;
    } else if (++t.syncs < type) {  // cyclic: every type-th SYNC
      continue;
    }
    t.syncs = 0;
    send_tpdo(pdo, f, out);
  }
}

void SimNode::event_tpdos(std::vector<can::Frame>& out) {
  can::Frame f;
  for (int pdo = 0; pdo < kPdoCount; ++pdo) {
    const Record r{true, true, false, pdo};
    if (synchronous(od_.get<std::uint8_t>({r.comm(), 2})) || !pack_tpdo(pdo, f)) continue;
    const Tpdo& t = tpdo_[static_cast<std::size_t>(pdo)];
    const double inhibit_s = od_.get<std::uint16_t>({r.comm(), 3}) * 1e-4;
    const double timer_s = od_.get<std::uint16_t>({r.comm(), 5}) * 1e-3;
    const double since = now_s_ - t.last_sent_s;
    const bool changed = !t.sent || !same_data(f, t.last);
    const bool timer_due = timer_s > 0.0 && since + 1e-9 >= timer_s;
    if ((changed && since + 1e-9 >= inhibit_s) || timer_due) send_tpdo(pdo, f, out);
  }
}

void SimNode::receive_rpdo(int pdo, const can::Frame& f, std::vector<can::Frame>& out) {
  const Record r{true, false, false, pdo};
  const std::uint8_t count = od_.get<std::uint8_t>({r.map(), 0});
  std::size_t bytes = 0;
  for (std::uint8_t s = 1; s <= count; ++s)
    bytes += (od_.get<std::uint32_t>({r.map(), s}) & 0xFF) / 8;
  Rpdo& rx = rpdo_[static_cast<std::size_t>(pdo)];
  if (f.dlc < bytes) {
    // Too short for its mapping: not processed at all (CiA 301), EMCY 0x8210 once.
    if (!rx.length_error) {
      rx.length_error = true;
      raise_error(
          out, 0x8210, canopen::error_register::kGeneric | canopen::error_register::kCommunication,
          {static_cast<std::uint8_t>(pdo + 1), f.dlc, static_cast<std::uint8_t>(bytes), 0, 0});
    }
    return;
  }
  if (rx.length_error) {
    rx.length_error = false;
    clear_error(out, canopen::error_register::kCommunication);
  }
  if (synchronous(od_.get<std::uint8_t>({r.comm(), 2}))) {
    rx.pending = true;  // takes effect at the next SYNC
    rx.frame = f;
    return;
  }
  unpack_rpdo(pdo, f, out);
}

void SimNode::take_sync_rpdos(std::vector<can::Frame>& out) {
  for (int pdo = 0; pdo < kPdoCount; ++pdo) {
    Rpdo& rx = rpdo_[static_cast<std::size_t>(pdo)];
    if (!rx.pending) continue;
    rx.pending = false;
    unpack_rpdo(pdo, rx.frame, out);
  }
}

void SimNode::unpack_rpdo(int pdo, const can::Frame& f, std::vector<can::Frame>& out) {
  const Record r{true, false, false, pdo};
  const std::uint8_t count = od_.get<std::uint8_t>({r.map(), 0});
  std::size_t offset = 0;
  // Every object first, then the application sees them (a controlword with its target).
  for (std::uint8_t s = 1; s <= count; ++s) {
    const std::uint32_t entry = od_.get<std::uint32_t>({r.map(), s});
    const std::size_t bytes = (entry & 0xFF) / 8;
    if (std::uint8_t* dst = od_.data(mapped_object(entry)); dst != nullptr)
      std::memcpy(dst, f.data.data() + offset, bytes);
    offset += bytes;
  }
  for (std::uint8_t s = 1; s <= count; ++s)
    if (const std::uint32_t entry = od_.get<std::uint32_t>({r.map(), s}); entry != 0)
      on_written(mapped_object(entry), out);
}

}  // namespace ankle::sim
