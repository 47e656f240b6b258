#include "ankle/sim/sim_node.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace ankle::sim {

using canopen::NmtState;
using canopen::SdoAbort;
namespace error_register = canopen::error_register;
using canopen::SdoMessage;
using Access = ObjectDictionary::Access;

SimNode::SimNode(std::uint8_t id, std::uint32_t device_type, std::string name)
    : id_(id), device_type_(device_type), name_(std::move(name)) {}

void SimNode::add_pdo_objects(int rpdos, int tpdos) {
  auto add = [this](std::uint16_t comm, std::uint32_t cob_id) {
    od_.add_value<std::uint32_t>({comm, 1}, Access::read_write, cob_id | 0x80000000U);
    od_.add_value<std::uint8_t>({comm, 2}, Access::read_write, 0xFF);
    const auto map = static_cast<std::uint16_t>(comm + 0x200);
    od_.add_value<std::uint8_t>({map, 0}, Access::read_write, 0);
    for (std::uint8_t s = 1; s <= 8; ++s)
      od_.add_value<std::uint32_t>({map, s}, Access::read_write, 0);
  };
  for (int n = 0; n < rpdos; ++n)
    add(static_cast<std::uint16_t>(0x1400 + n),
        static_cast<std::uint32_t>(0x200 + 0x100 * n + id_));
  for (int n = 0; n < tpdos; ++n)
    add(static_cast<std::uint16_t>(0x1800 + n),
        static_cast<std::uint32_t>(0x180 + 0x100 * n + id_));
}

void SimNode::power_on(std::vector<can::Frame>& out) {
  od_ = ObjectDictionary{};
  od_.add_value<std::uint32_t>({0x1000, 0}, Access::read_only, device_type_);
  od_.add_value<std::uint8_t>({0x1001, 0}, Access::read_only, 0);
  od_.add_value<std::uint32_t>({0x1006, 0}, Access::read_write, 2000);
  od_.add({0x1008, 0}, Access::read_only, std::vector<std::uint8_t>(name_.begin(), name_.end()));
  od_.add_value<std::uint16_t>({canopen::kIndexProducerHeartbeat, 0}, Access::read_write, 0);
  od_.add_value<std::uint8_t>({0x1018, 0}, Access::read_only, 1);
  od_.add_value<std::uint32_t>({0x1018, 1}, Access::read_only, 0x00A4C1E0);  // vendor id
  od_.add({0x2F00, 0}, Access::read_write, {}, true);  // scratch domain for segmented transfers
  // Error history: :00 how many (write 0 to clear), :01 the newest.
  od_.add_value<std::uint8_t>({canopen::kIndexErrorHistory, 0}, Access::read_write, 0);
  for (std::uint8_t sub = 1; sub <= kHistoryDepth; ++sub)
    od_.add_value<std::uint32_t>({canopen::kIndexErrorHistory, sub}, Access::read_only, 0);
  // Heartbeat consumer, one entry: disabled until the master configures it, as on most drives.
  od_.add_value<std::uint8_t>({canopen::kIndexConsumerHeartbeat, 0}, Access::read_only, 1);
  od_.add_value<std::uint32_t>({canopen::kIndexConsumerHeartbeat, 1}, Access::read_write, 0);
  od_.add_value<std::uint8_t>({canopen::kIndexErrorBehaviour, 0}, Access::read_only, 1);
  od_.add_value<std::uint8_t>(
      {canopen::kIndexErrorBehaviour, 1}, Access::read_write,
      static_cast<std::uint8_t>(canopen::ErrorBehaviour::pre_operational));  // CiA 301 default
  add_objects();
  transfer_ = {};
  watching_ = false;
  nmt_ = NmtState::pre_operational;
  next_heartbeat_s_ = now_s_;
  if (!silent) out.push_back(canopen::heartbeat_frame(id_, NmtState::boot_up));
}

void SimNode::advance_to(double now_s, std::vector<can::Frame>& out) {
  now_s_ = now_s;
  if (nmt_ == NmtState::boot_up) return;
  if (watching_) {
    const auto time_ms = static_cast<std::uint16_t>(
        od_.get<std::uint32_t>({canopen::kIndexConsumerHeartbeat, 1}) & 0xFFFF);
    if (time_ms == 0) {
      watching_ = false;
    } else if (now_s - master_heard_s_ > time_ms * 1e-3) {
      watching_ = false;  // until its next heartbeat (CiA 301)
      master_lost(out);
    }
  }
  const std::uint16_t period_ms = od_.get<std::uint16_t>({canopen::kIndexProducerHeartbeat, 0});
  if (period_ms == 0) return;
  if (now_s + 1e-9 >= next_heartbeat_s_) {
    if (!silent) out.push_back(canopen::heartbeat_frame(id_, nmt_));
    next_heartbeat_s_ = std::max(next_heartbeat_s_ + period_ms * 1e-3, now_s);
  }
}

void SimNode::report(std::string what) const {
  if (sink_) sink_({now_s_, id_, std::move(what)});
}

namespace {
/// "0x8130" (digits: how many hex digits)
std::string hex(unsigned value, int digits) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%0*X", digits, value);
  return text;
}
}  // namespace

void SimNode::raise_error(std::vector<can::Frame>& out, std::uint16_t code,
                          std::uint8_t register_bits,
                          const std::array<std::uint8_t, 5>& manufacturer) {
  const auto reg = static_cast<std::uint8_t>(
      od_.get<std::uint8_t>({canopen::kIndexErrorRegister, 0}) | register_bits);
  od_.set<std::uint8_t>({canopen::kIndexErrorRegister, 0}, reg);
  for (std::uint8_t sub = kHistoryDepth; sub > 1; --sub)
    od_.set<std::uint32_t>(
        {canopen::kIndexErrorHistory, sub},
        od_.get<std::uint32_t>({canopen::kIndexErrorHistory, static_cast<std::uint8_t>(sub - 1)}));
  od_.set<std::uint32_t>({canopen::kIndexErrorHistory, 1}, code);
  od_.set<std::uint8_t>(
      {canopen::kIndexErrorHistory, 0},
      std::min<std::uint8_t>(kHistoryDepth,
                             od_.get<std::uint8_t>({canopen::kIndexErrorHistory, 0}) + 1));
  if (silent || nmt_ == NmtState::stopped) return;  // EMCY is not sent in stopped
  out.push_back(canopen::emcy_frame(id_, {code, reg, manufacturer}));
  report("EMCY " + hex(code, 4) + ", error register " + hex(reg, 2));
}

void SimNode::clear_error(std::vector<can::Frame>& out, std::uint8_t register_bits) {
  const auto before = od_.get<std::uint8_t>({canopen::kIndexErrorRegister, 0});
  auto reg = static_cast<std::uint8_t>(before & ~register_bits);
  if ((reg & ~error_register::kGeneric) == 0) reg = 0;  // generic stands for the others
  od_.set<std::uint8_t>({canopen::kIndexErrorRegister, 0}, reg);
  if (before == 0 || reg != 0 || silent || nmt_ == NmtState::stopped) return;
  out.push_back(canopen::emcy_frame(id_, {canopen::emcy_code::kErrorReset, 0, {}}));
  report("EMCY 0x0000 (error reset), error register 0x00");
}

void SimNode::watch_master(const can::Frame& f, std::vector<can::Frame>& out) {
  const std::uint32_t entry = od_.get<std::uint32_t>({canopen::kIndexConsumerHeartbeat, 1});
  const auto master = static_cast<std::uint8_t>((entry >> 16) & 0x7F);
  if (master == 0 || (entry & 0xFFFF) == 0 || f.id != canopen::kHeartbeatBase + master || f.dlc < 1)
    return;
  master_heard_s_ = now_s_;
  if (watching_) return;
  watching_ = true;
  if (od_.get<std::uint8_t>({canopen::kIndexErrorRegister, 0}) & error_register::kCommunication) {
    report("master heartbeat heard again: communication error cleared (still " +
           std::string(canopen::to_string(nmt_)) + ")");
    clear_error(out, error_register::kCommunication);
  }
}

void SimNode::master_lost(std::vector<can::Frame>& out) {
  const std::uint32_t entry = od_.get<std::uint32_t>({canopen::kIndexConsumerHeartbeat, 1});
  report("master heartbeat (node " + hex((entry >> 16) & 0x7F, 2) + ") lost: none for " +
         std::to_string(entry & 0xFFFF) + " ms");
  const std::array<std::uint8_t, 5> what = on_master_lost();
  raise_error(out, canopen::emcy_code::kHeartbeatError,
              error_register::kGeneric | error_register::kCommunication, what);
  const auto behaviour = static_cast<canopen::ErrorBehaviour>(
      od_.get<std::uint8_t>({canopen::kIndexErrorBehaviour, 1}));
  if (behaviour == canopen::ErrorBehaviour::pre_operational && nmt_ == NmtState::operational) {
    nmt_ = NmtState::pre_operational;
    report("NMT pre-operational (0x1029:01 = 0): PDOs and SYNC ignored until an NMT start");
  } else if (behaviour == canopen::ErrorBehaviour::stopped) {
    nmt_ = NmtState::stopped;
    report("NMT stopped (0x1029:01 = 2)");
  }
}

void SimNode::handle(const can::Frame& f, std::vector<can::Frame>& out) {
  if (f.extended || f.remote || f.error || nmt_ == NmtState::boot_up) return;
  if ((f.id & 0x780) == canopen::kHeartbeatBase) {
    watch_master(f, out);
    return;
  }
  if (f.id == canopen::kNmtId && f.dlc >= 2 && (f.data[1] == 0 || f.data[1] == id_)) {
    switch (static_cast<canopen::NmtCommand>(f.data[0])) {
      case canopen::NmtCommand::start:
        nmt_ = NmtState::operational;
        break;
      case canopen::NmtCommand::stop:
        nmt_ = NmtState::stopped;
        break;
      case canopen::NmtCommand::enter_pre_operational:
        nmt_ = NmtState::pre_operational;
        break;
      case canopen::NmtCommand::reset_node:
      case canopen::NmtCommand::reset_communication:
        power_on(out);
        break;
    }
    return;
  }
  if (silent) return;
  if (f.id == canopen::kSdoRequestBase + id_ && nmt_ != NmtState::stopped) {
    handle_sdo(f, out);
    return;
  }
  if (nmt_ != NmtState::operational) return;
  if (f.id == canopen::kSyncId) {
    on_sync(out);
    return;
  }
  for (int pdo = 0; pdo < 4; ++pdo) {
    const std::uint32_t cob = od_.get<std::uint32_t>({static_cast<std::uint16_t>(0x1400 + pdo), 1});
    if (od_.data({static_cast<std::uint16_t>(0x1400 + pdo), 1}) == nullptr) break;
    if ((cob & 0x80000000U) == 0 && (cob & 0x7FF) == f.id) {
      unpack_rpdo(pdo, f);
      on_rpdo(pdo);
      return;
    }
  }
}

bool SimNode::pack_tpdo(int pdo, can::Frame& frame) {
  const auto comm = static_cast<std::uint16_t>(0x1800 + pdo);
  if (od_.data({comm, 1}) == nullptr) return false;
  const std::uint32_t cob = od_.get<std::uint32_t>({comm, 1});
  if (cob & 0x80000000U) return false;
  const auto map = static_cast<std::uint16_t>(comm + 0x200);
  const std::uint8_t count = od_.get<std::uint8_t>({map, 0});
  frame = can::Frame{};
  frame.id = cob & 0x7FF;
  std::size_t offset = 0;
  for (std::uint8_t s = 1; s <= count; ++s) {
    const std::uint32_t entry = od_.get<std::uint32_t>({map, s});
    const ObjectAddress a{static_cast<std::uint16_t>(entry >> 16),
                          static_cast<std::uint8_t>(entry >> 8)};
    const std::size_t bytes = (entry & 0xFF) / 8;
    const std::uint8_t* src = od_.data(a);
    if (src == nullptr || offset + bytes > 8) return false;
    std::memcpy(frame.data.data() + offset, src, bytes);
    offset += bytes;
  }
  frame.dlc = static_cast<std::uint8_t>(offset);
  return true;
}

void SimNode::unpack_rpdo(int pdo, const can::Frame& f) {
  const auto map = static_cast<std::uint16_t>(0x1600 + pdo);
  const std::uint8_t count = od_.get<std::uint8_t>({map, 0});
  std::size_t offset = 0;
  for (std::uint8_t s = 1; s <= count; ++s) {
    const std::uint32_t entry = od_.get<std::uint32_t>({map, s});
    const ObjectAddress a{static_cast<std::uint16_t>(entry >> 16),
                          static_cast<std::uint8_t>(entry >> 8)};
    const std::size_t bytes = (entry & 0xFF) / 8;
    std::uint8_t* dst = od_.data(a);
    if (dst == nullptr || offset + bytes > f.dlc) return;
    std::memcpy(dst, f.data.data() + offset, bytes);
    offset += bytes;
  }
}

void SimNode::emit_tpdos(std::vector<can::Frame>& out) {
  can::Frame f;
  for (int pdo = 0; pdo < 4; ++pdo)
    if (pack_tpdo(pdo, f)) out.push_back(f);
}

void SimNode::handle_sdo(const can::Frame& f, std::vector<can::Frame>& out) {
  const SdoMessage m = canopen::decode_sdo_request(f);
  auto abort = [&](ObjectAddress a, std::error_code ec) {
    transfer_.active = false;
    out.push_back(canopen::sdo_abort(canopen::kSdoResponseBase + id_, a,
                                     static_cast<std::uint32_t>(ec.value())));
  };
  // Mapping entries must name mappable objects (CiA 301 abort 0x06040041).
  auto checked_write = [&](ObjectAddress a, std::span<const std::uint8_t> data) -> std::error_code {
    for (const RefusedWrite& r : refused_)
      if (r.address == a) return canopen::sdo_error(r.abort_code);
    if (a.index == canopen::kIndexErrorHistory && a.subindex == 0) {
      if (data.size() != 1) return SdoAbort::length_mismatch;
      if (data[0] != 0) return SdoAbort::value_range;  // only 0: clear the history
      for (std::uint8_t sub = 1; sub <= kHistoryDepth; ++sub)
        od_.set<std::uint32_t>({canopen::kIndexErrorHistory, sub}, 0);
    }
    if (a.index == canopen::kIndexConsumerHeartbeat) watching_ = false;  // re-armed by the next
    if (((a.index >= 0x1600 && a.index < 0x1800) || (a.index >= 0x1A00 && a.index < 0x1C00)) &&
        a.subindex > 0 && data.size() == 4) {
      std::uint32_t entry = 0;
      std::memcpy(&entry, data.data(), 4);
      const ObjectAddress mapped{static_cast<std::uint16_t>(entry >> 16),
                                 static_cast<std::uint8_t>(entry >> 8)};
      if (entry != 0 && od_.mappable_bits(mapped) != static_cast<int>(entry & 0xFF))
        return SdoAbort::cannot_map;
    }
    const std::error_code ec = od_.write(a, data);
    if (!ec) on_sdo_download(a);
    return ec;
  };
  switch (m.kind) {
    case SdoMessage::Kind::download_expedited:
      if (const auto ec = checked_write(m.address, std::span(m.data.data(), m.length)))
        return abort(m.address, ec);
      out.push_back(canopen::sdo_download_initiate_ok(id_, m.address));
      return;
    case SdoMessage::Kind::download_initiate:
      transfer_ = {true, false, false, m.address, m.value, {}, 0};
      out.push_back(canopen::sdo_download_initiate_ok(id_, m.address));
      return;
    case SdoMessage::Kind::download_segment: {
      if (!transfer_.active || transfer_.upload) return abort({}, SdoAbort::invalid_command);
      if (m.toggle != transfer_.toggle) return abort(transfer_.address, SdoAbort::toggle_bit);
      transfer_.buffer.insert(transfer_.buffer.end(), m.data.begin(), m.data.begin() + m.length);
      if (transfer_.buffer.size() > transfer_.size)
        return abort(transfer_.address, SdoAbort::length_mismatch);
      if (m.last) {
        transfer_.active = false;
        if (transfer_.buffer.size() != transfer_.size)
          return abort(transfer_.address, SdoAbort::length_mismatch);
        if (const auto ec = checked_write(transfer_.address, transfer_.buffer))
          return abort(transfer_.address, ec);
      }
      out.push_back(canopen::sdo_download_segment_ok(id_, transfer_.toggle));
      transfer_.toggle = !transfer_.toggle;
      return;
    }
    case SdoMessage::Kind::upload_initiate: {
      std::vector<std::uint8_t> value;
      if (const auto ec = od_.read(m.address, value)) return abort(m.address, ec);
      if (value.size() <= 4) {
        out.push_back(canopen::sdo_upload_expedited(id_, m.address, value));
        return;
      }
      transfer_ = {
          true, true, false, m.address, static_cast<std::uint32_t>(value.size()), std::move(value),
          0};
      out.push_back(canopen::sdo_upload_initiate_ok(id_, m.address, transfer_.size));
      return;
    }
    case SdoMessage::Kind::upload_segment: {
      if (!transfer_.active || !transfer_.upload) return abort({}, SdoAbort::invalid_command);
      if (m.toggle != transfer_.toggle) return abort(transfer_.address, SdoAbort::toggle_bit);
      const std::size_t n = std::min<std::size_t>(7, transfer_.buffer.size() - transfer_.offset);
      const bool last = transfer_.offset + n == transfer_.buffer.size();
      out.push_back(canopen::sdo_upload_segment_data(
          id_, transfer_.toggle, std::span(transfer_.buffer.data() + transfer_.offset, n), last));
      transfer_.offset += n;
      transfer_.toggle = !transfer_.toggle;
      if (last) transfer_.active = false;
      return;
    }
    case SdoMessage::Kind::abort:
      transfer_.active = false;
      return;
    default:
      return abort(m.address, SdoAbort::invalid_command);
  }
}

}  // namespace ankle::sim
