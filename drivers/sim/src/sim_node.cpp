// SimNode's NMT, heartbeat, EMCY and the watch on the master; its SDO server is in sim_sdo.cpp,
// its PDOs in sim_pdo.cpp.
#include "ankle/sim/sim_node.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "node_objects.hpp"

namespace ankle::sim {

using canopen::NmtState;
namespace error_register = canopen::error_register;

namespace {
using detail::kCobInvalid;
using detail::kIndexEmcyCobId;
using detail::kIndexSyncCobId;

/// "0x8130" (digits: how many hex digits)
std::string hex(unsigned value, int digits) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%0*X", digits, value);
  return buffer;
}
}  // namespace

SimNode::SimNode(std::uint8_t id, const canopen::Eds& eds) : id_(id), eds_(eds) {}

void SimNode::power_on(std::vector<can::Frame>& out) {
  // The defaults are the EDS's; a quirk then departs from them as a wrong firmware would.
  od_.load(eds_, id_);
  if (quirks_.device_type) od_.set<std::uint32_t>({0x1000, 0}, *quirks_.device_type);
  if (identity_) {
    od_.set<std::uint32_t>({0x1018, 1}, identity_->vendor_id);
    od_.set<std::uint32_t>({0x1018, 2}, identity_->product_code);
    od_.set<std::uint32_t>({0x1018, 3}, identity_->revision);
  }
  tpdo_ = {};
  rpdo_ = {};
  add_objects();
  transfer_ = {};
  watching_ = false;
  nmt_ = NmtState::pre_operational;
  next_heartbeat_s_ = now_s_;
  if (!silent) out.push_back(canopen::heartbeat_frame(id_, NmtState::boot_up));
}

bool SimNode::is_sync(const can::Frame& f) const noexcept {
  if (f.extended || f.remote || f.error) return false;
  return (od_.get<std::uint32_t>({kIndexSyncCobId, 0}) & 0x7FF) == f.id;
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
  if (nmt_ == NmtState::operational) event_tpdos(out);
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

can::Frame SimNode::emcy(const canopen::Emcy& e) const noexcept {
  can::Frame f = canopen::emcy_frame(id_, e);
  f.id = od_.get<std::uint32_t>({kIndexEmcyCobId, 0}) & 0x7FF;
  return f;
}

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
  // EMCY is not sent in stopped, nor while 0x1014 says it is not valid.
  if (silent || nmt_ == NmtState::stopped ||
      (od_.get<std::uint32_t>({kIndexEmcyCobId, 0}) & kCobInvalid))
    return;
  out.push_back(emcy({code, reg, manufacturer}));
  report("EMCY " + hex(code, 4) + ", error register " + hex(reg, 2));
}

void SimNode::clear_error(std::vector<can::Frame>& out, std::uint8_t register_bits) {
  const auto before = od_.get<std::uint8_t>({canopen::kIndexErrorRegister, 0});
  auto reg = static_cast<std::uint8_t>(before & ~register_bits);
  if ((reg & ~error_register::kGeneric) == 0) reg = 0;  // generic stands for the others
  od_.set<std::uint8_t>({canopen::kIndexErrorRegister, 0}, reg);
  if (before == 0 || reg != 0 || silent || nmt_ == NmtState::stopped ||
      (od_.get<std::uint32_t>({kIndexEmcyCobId, 0}) & kCobInvalid))
    return;
  out.push_back(emcy({canopen::emcy_code::kErrorReset, 0, {}}));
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
  // Remote frames are not answered: no PDO of these nodes allows RTR.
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
  if (nmt_ != NmtState::operational) return;  // PDOs and SYNC only in operational
  if (is_sync(f)) {
    on_sync(out);
    event_tpdos(out);  // what the application changed at this SYNC
    return;
  }
  for (int pdo = 0; pdo < kPdoCount; ++pdo) {
    const std::uint32_t cob = od_.get<std::uint32_t>({static_cast<std::uint16_t>(0x1400 + pdo), 1});
    if ((cob & kCobInvalid) == 0 && (cob & 0x7FF) == f.id) {
      receive_rpdo(pdo, f, out);
      return;
    }
  }
}

}  // namespace ankle::sim
