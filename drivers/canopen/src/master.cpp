#include "ankle/canopen/master.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <thread>

#include "ankle/can/bus_load.hpp"
#include "ankle/can/little_endian.hpp"
#include "ankle/canopen/cia401.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/sdo.hpp"
#include "pdo_set.hpp"

namespace ankle::canopen {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kStatusPollS = 0.1;

}  // namespace

std::vector<can::CanFilter> receive_filters(const MasterConfig& config) {
  validate(config.bus);
  const pdo::Plan plan = pdo::make_plan(config.bus);
  std::vector<can::CanFilter> f;
  auto add = [&f](std::uint32_t id) { f.push_back({id, can::kStandardIdMask}); };
  for (const pdo::NodePlan& n : plan.used()) {
    for (const std::uint32_t base : {kEmcyBase, kSdoResponseBase, kHeartbeatBase})
      add(base + n.node);
    for (const pdo::Spec& s : n.used())
      if (s.transmit()) add(s.cob_id);
  }
  return f;
}

std::string_view to_string(EventKind k) noexcept {
  constexpr std::array<std::string_view, 10> names = {
      "boot_up",   "heartbeat_lost", "heartbeat_restored", "nmt_state",          "emcy",
      "bus_state", "logged_error",   "transport_error",    "transport_restored", "pdo_length"};
  const auto i = static_cast<std::size_t>(k);
  return i < names.size() ? names[i] : "unknown";
}

namespace {

WireScale scale_of(const DriveDescription& d) {
  const double sign = d.units.inverted ? -1.0 : 1.0;
  return {sign / d.units.increments_per_m, sign / d.units.velocity_increments_per_m_s,
          d.force.newton_per_unit, d.effort ? sign * d.effort->newton_per_unit : 0.0};
}

/// Every frame the plan sends or receives each cycle, and the heartbeats: the bus-load budget.
std::vector<can::PeriodicFrame> frame_set(const pdo::Plan& plan, const MasterConfig& c) {
  std::vector<can::PeriodicFrame> frames;
  frames.push_back({"SYNC", 0, c.cycle_hz});
  for (const pdo::NodePlan& n : plan.used()) {
    const std::string node = " node " + std::to_string(n.node);
    for (const pdo::Spec& s : n.used())
      frames.push_back({(s.transmit() ? "TPDO" : "RPDO") + std::to_string(s.number()) + node,
                        s.bytes(), c.cycle_hz});
    frames.push_back({"heartbeat" + node, 1, 1000.0 / c.heartbeat_producer_ms});
  }
  if (c.master_heartbeat_ms > 0)
    frames.push_back({"heartbeat master", 1, 1000.0 / c.master_heartbeat_ms});
  return frames;
}

}  // namespace

Master::Master(can::Transport& bus, MasterConfig config) : bus_(bus), config_(std::move(config)) {
  if (!(config_.cycle_hz > 0.0 && config_.cycle_hz <= 10000.0))  // NaN fails
    throw std::invalid_argument("canopen::MasterConfig::cycle_hz " +
                                std::to_string(config_.cycle_hz) +
                                ": set it to the loop rate (1..10000 Hz)");
  validate(config_.bus);
  plan_ = std::make_unique<const pdo::Plan>(pdo::make_plan(config_.bus));
  slot_count_ = plan_->node_count;
  const auto frames = frame_set(*plan_, config_);
  can::require_bus_load_within(frames, config_.bitrate_bps, config_.max_bus_load);
  bus_load_ = can::worst_case_bus_load(frames, config_.bitrate_bps).fraction;
  nmt_state_.fill(NmtState::pre_operational);
  for (int i = 0; i < kDriveCount; ++i)
    drives_[static_cast<std::size_t>(i)].scale =
        scale_of(config_.bus.legs[static_cast<std::size_t>(i)]);
  for (const pdo::NodePlan& n : plan_->used()) {
    for (std::size_t p = 0; p < n.pdo_count; ++p)
      if (n.pdos[p].transmit()) rx_[rx_count_++] = {n.pdos[p].cob_id, n.slot, static_cast<int>(p)};
  }
}

Master::~Master() = default;

int Master::drive_index(std::uint8_t node) const noexcept {
  for (int i = 0; i < kDriveCount; ++i)
    if (config_.bus.legs[static_cast<std::size_t>(i)].node == node) return i;
  return -1;
}

int Master::slot_of(std::uint8_t node) const noexcept {
  for (const pdo::NodePlan& n : plan_->used())
    if (n.node == node) return n.slot;
  return -1;
}

std::uint8_t Master::node_of(int slot) const noexcept {
  const pdo::NodePlan* n = plan_->slot(slot);
  return n != nullptr ? n->node : config_.bus.strap_io.node;
}

void Master::push(const MasterEvent& e) noexcept {
  if (event_count_ == kEventCapacity) {
    ++dropped_events_;
    return;
  }
  events_[(event_head_ + event_count_) % kEventCapacity] = e;
  ++event_count_;
}

bool Master::pop_event(MasterEvent& e) noexcept {
  if (event_count_ == 0) return false;
  e = events_[event_head_];
  event_head_ = (event_head_ + 1) % kEventCapacity;
  --event_count_;
  return true;
}

void Master::note(std::error_code ec, bool sending) noexcept {
  if (!can::is_link_failure(ec)) return;
  ++(sending ? health_.send_errors : health_.receive_errors);
  transport_errors_.fetch_add(1, std::memory_order_relaxed);
  health_.last_error = ec;
  cycle_failed_ = true;
}

void Master::poll(double now_s) noexcept {
  can::Frame f;
  for (;;) {
    const std::error_code ec = bus_.receive(f, std::chrono::microseconds(0));
    if (ec == can::TransportError::timeout) break;
    if (ec == can::TransportError::invalid_frame) continue;
    if (ec) {
      note(ec, false);
      break;
    }
    handle(f, now_s);
  }
  // A drive answers a SYNC within its cycle: by the next poll its answers are in. Counting the
  // drives that missed it here, not at the next SYNC, lets the loop see a quiet load cell in
  // the same cycle (docs/safety.md, force_missing within 3 cycles).
  if (sync_sent_) {
    count_answers();
    sync_sent_ = false;
  }
  last_poll_s_ = now_s;
  const double timeout = config_.heartbeat_timeout_factor * config_.heartbeat_producer_ms * 1e-3;
  for (const pdo::NodePlan& n : plan_->used()) {
    const auto slot = static_cast<std::size_t>(n.slot);
    if (heartbeat_lost_[slot] || now_s - last_heartbeat_s_[slot] <= timeout) continue;
    heartbeat_lost_[slot] = true;
    MasterEvent e;
    e.kind = EventKind::heartbeat_lost;
    e.node = n.node;
    e.t_s = now_s;
    push(e);
  }
  produce_heartbeat(now_s);
  for (int i = 0; i < kDriveCount; ++i)
    poll_statusword(i, now_s);
  for (CyclicSdo& c : cyclic_sdo_) {
    if (c.state == CyclicSdo::State::pending && now_s - c.sent_s > kCyclicSdoTimeoutS) {
      c.state = CyclicSdo::State::failed;
      c.abort_code = static_cast<std::uint32_t>(SdoAbort::timeout);
    }
  }
}

bool Master::request_download(int drive, ObjectAddress a, std::int32_t value, std::uint8_t bytes,
                              double now_s) noexcept {
  if (drive < 0 || drive >= kDriveCount || (bytes != 1 && bytes != 2 && bytes != 4)) return false;
  CyclicSdo& c = cyclic_sdo_[static_cast<std::size_t>(drive)];
  if (c.state == CyclicSdo::State::pending) return false;
  std::array<std::uint8_t, 4> data{};
  can::put_le(data.data(), value);
  c = {CyclicSdo::State::pending, a, value, 0, now_s};
  note(bus_.send(sdo_download_expedited(config_.bus.legs[static_cast<std::size_t>(drive)].node, a,
                                        std::span(data.data(), bytes))),
       true);
  return true;
}

bool Master::request_upload(int drive, ObjectAddress a, double now_s) noexcept {
  if (drive < 0 || drive >= kDriveCount) return false;
  CyclicSdo& c = cyclic_sdo_[static_cast<std::size_t>(drive)];
  if (c.state == CyclicSdo::State::pending) return false;
  c = {CyclicSdo::State::pending, a, 0, 0, now_s};
  note(bus_.send(sdo_upload_initiate(config_.bus.legs[static_cast<std::size_t>(drive)].node, a)),
       true);
  return true;
}

void Master::poll_statusword(int drive, double now_s) noexcept {
  const auto s = static_cast<std::size_t>(drive);
  const NmtState state = nmt_state_[s];
  if (booting_ || state == NmtState::operational || state == NmtState::stopped ||
      heartbeat_lost_[s] || now_s < next_status_poll_s_[s])
    return;
  next_status_poll_s_[s] = now_s + kStatusPollS;
  (void)bus_.send(sdo_upload_initiate(config_.bus.legs[s].node, {kIndexStatusword, 0}));
}

void Master::produce_heartbeat(double now_s) noexcept {
  if (config_.master_heartbeat_ms == 0) return;
  // A microsecond of slack: a cycle scheduled exactly on the period must not slip a cycle
  // to rounding.
  if (heartbeat_started_ && now_s + 1e-6 < next_heartbeat_s_) return;
  note(bus_.send(heartbeat_frame(config_.master_node, NmtState::operational)), true);
  ++heartbeats_sent_;
  const double period = config_.master_heartbeat_ms * 1e-3;
  // Keep to the period's grid; after a stall (the loop stood still) start afresh from now.
  next_heartbeat_s_ = heartbeat_started_ && now_s - next_heartbeat_s_ < period
                          ? next_heartbeat_s_ + period
                          : now_s + period;
  heartbeat_started_ = true;
}

void Master::handle(const can::Frame& f, double now_s) noexcept {
  frames_received_.fetch_add(1, std::memory_order_relaxed);
  MasterEvent e;
  e.t_s = now_s;
  if (f.error) {
    if (const auto state = can::decode_bus_state(f)) {
      e.kind = EventKind::bus_state;
      e.bus = *state;
      push(e);
    }
    return;
  }
  if (f.extended || f.remote) return;
  const auto node = static_cast<std::uint8_t>(f.id & 0x7F);
  const std::uint32_t function = f.id & 0x780;
  if (function == kHeartbeatBase && f.dlc >= 1) {
    const int slot = slot_of(node);
    if (slot < 0) return;
    const auto s = static_cast<std::size_t>(slot);
    const auto state = static_cast<NmtState>(f.data[0] & 0x7F);
    last_heartbeat_s_[s] = now_s;
    if (heartbeat_lost_[s]) {
      heartbeat_lost_[s] = false;
      e.kind = EventKind::heartbeat_restored;
      e.node = node;
      push(e);
    }
    if (state == NmtState::boot_up) {
      booted_[s] = true;
      if (!booting_) {  // a boot-up in operation: the node rebooted and lost its configuration
        rebooted_[s] = true;
        e.kind = EventKind::boot_up;
        e.node = node;
        push(e);
      }
    } else if (state != nmt_state_[s] && !booting_ && state != NmtState::operational) {
      e.kind = EventKind::nmt_state;
      e.node = node;
      e.nmt = state;
      push(e);
    }
    nmt_state_[s] = state;
    return;
  }
  if (function == kEmcyBase && node != 0) {
    if (const auto emcy = decode_emcy(f)) {
      e.kind = EventKind::emcy;
      e.node = node;
      e.emcy = *emcy;
      push(e);
    }
    return;
  }
  const int d = drive_index(node);
  if (d >= 0 && f.id == kSdoResponseBase + node) {  // the answer to poll_statusword()
    DriveFeedback& fb = drives_[static_cast<std::size_t>(d)];
    const SdoMessage m = decode_sdo_response(f);
    CyclicSdo& c = cyclic_sdo_[static_cast<std::size_t>(d)];
    if (c.state == CyclicSdo::State::pending && m.address == c.address) {
      if (m.kind == SdoMessage::Kind::abort) {
        c.state = CyclicSdo::State::failed;
        c.abort_code = m.value;
      } else if (m.kind == SdoMessage::Kind::download_initiate_ok) {
        c.state = CyclicSdo::State::done;
      } else if (m.kind == SdoMessage::Kind::upload_expedited && m.length >= 1) {
        c.value = m.length == 1   ? static_cast<std::int8_t>(m.data[0])
                  : m.length == 2 ? can::get_le<std::int16_t>(m.data.data())
                                  : can::get_le<std::int32_t>(m.data.data());
        c.state = CyclicSdo::State::done;
      }
      return;
    }
    if (m.kind == SdoMessage::Kind::upload_expedited &&
        m.address == ObjectAddress{kIndexStatusword, 0} && m.length >= 2) {
      fb.statusword = can::get_le<std::uint16_t>(m.data.data());
      ++fb.sdo_status_count;
    }
    return;
  }
  for (std::size_t i = 0; i < rx_count_; ++i)
    if (rx_[i].cob_id == f.id) return decode(f, rx_[i].slot, rx_[i].pdo, now_s);
}

void Master::decode(const can::Frame& f, int slot, int pdo_index, double now_s) noexcept {
  const pdo::NodePlan& n = *plan_->slot(slot);
  const pdo::Spec& spec = n.pdos[static_cast<std::size_t>(pdo_index)];
  // A PDO of another length than mapped is not read at all (docs/can.md): its bytes are not
  // the objects the master thinks they are. A force missing then counts as no force.
  PdoLengthFault* fault = n.kind == pdo::NodeKind::io ? &io_.pdo_length : nullptr;
  if (n.kind == pdo::NodeKind::drive) fault = &drives_[static_cast<std::size_t>(slot)].pdo_length;
  if (n.kind == pdo::NodeKind::force) {
    // The measuring node's fault is every leg's whose force it carries.
    bool ok = true;
    for (std::size_t i = 0; i < spec.count; ++i)
      ok = check_length(f, spec.bytes(), drives_[spec.mapped[i].leg].pdo_length, now_s) && ok;
    if (!ok) return;
  } else if (!check_length(f, spec.bytes(), *fault, now_s)) {
    return;
  }
  const std::uint8_t* data = f.data.data();
  bool position = false;
  for (std::size_t i = 0; i < spec.count; ++i) {
    const pdo::Mapped& m = spec.mapped[i];
    DriveFeedback& fb = drives_[m.leg];
    std::int32_t value = 0;
    switch (m.bits()) {
      case 8:
        value = *data;
        break;
      case 16:
        value = m.is_signed ? can::get_le<std::int16_t>(data) : can::get_le<std::uint16_t>(data);
        break;
      default:
        value = can::get_le<std::int32_t>(data);
        break;
    }
    data += m.bits() / 8;
    switch (m.field) {
      case pdo::Field::statusword:
        fb.statusword = static_cast<std::uint16_t>(value);
        break;
      case pdo::Field::position:
        fb.position_increments = value;
        position = true;
        break;
      case pdo::Field::velocity:
        fb.velocity_increments_s = value;
        break;
      case pdo::Field::effort:
        fb.effort_units = value;
        ++fb.effort_count;
        break;
      case pdo::Field::force:
        fb.force_units = value;
        ++fb.force_count;
        ++fb.force_since_sync;
        break;
      case pdo::Field::inputs:
        io_.strap_closed = (value & io_bit::kStrapClosed) != 0;
        io_.stop_pressed = (value & io_bit::kStopPressed) != 0;
        ++io_.count;
        break;
      default:
        break;
    }
  }
  if (position) {
    DriveFeedback& fb = drives_[static_cast<std::size_t>(slot)];
    ++fb.tpdo1_count;
    ++fb.tpdo1_since_sync;
    fb.last_tpdo1_s = now_s;
  }
}

bool Master::check_length(const can::Frame& f, std::uint8_t expected, PdoLengthFault& fault,
                          double now_s) noexcept {
  if (f.dlc == expected) {
    // The fault is over once every PDO of the node has its length again; one good frame of
    // the PDO that was wrong is what shows it.
    if (fault.active && fault.cob_id == f.id) fault.active = false;
    return true;
  }
  if (!fault.active) {
    fault = {true, static_cast<std::uint16_t>(f.id), expected, f.dlc};
    MasterEvent e;
    e.kind = EventKind::pdo_length;
    e.node = static_cast<std::uint8_t>(f.id & 0x7F);
    e.t_s = now_s;
    e.cob_id = fault.cob_id;
    e.expected_bytes = expected;
    e.received_bytes = f.dlc;
    push(e);
  }
  return false;
}

void Master::set_drive_command(int drive, std::uint16_t controlword,
                               std::int32_t target_increments) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  controlwords_[static_cast<std::size_t>(drive)] = controlword;
  targets_[static_cast<std::size_t>(drive)] = target_increments;
}

void Master::set_drive_target(int drive, std::uint16_t controlword, double target_m) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  // A non-finite target (a failed computation upstream) holds the drive where it is.
  if (!std::isfinite(target_m)) return hold_drive(drive, controlword);
  constexpr double max_increments = std::numeric_limits<std::int32_t>::max();
  const double increments =
      std::clamp(target_m / drives_[static_cast<std::size_t>(drive)].scale.m_per_increment,
                 -max_increments, max_increments);
  set_drive_command(drive, controlword, static_cast<std::int32_t>(std::lround(increments)));
}

void Master::hold_drive(int drive, std::uint16_t controlword) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  set_drive_command(drive, controlword,
                    drives_[static_cast<std::size_t>(drive)].position_increments);
}

void Master::count_answers() noexcept {
  for (DriveFeedback& fb : drives_) {
    if (fb.tpdo1_count > 0) {
      fb.missed_cycles = fb.tpdo1_since_sync == 0 ? fb.missed_cycles + 1 : 0;
      fb.force_missed_cycles = fb.force_since_sync == 0 ? fb.force_missed_cycles + 1 : 0;
    }
    fb.tpdo1_since_sync = 0;
    fb.force_since_sync = 0;
  }
}

void Master::send_cycle() noexcept {
  for (const pdo::NodePlan& n : plan_->used()) {
    for (const pdo::Spec& spec : n.used()) {
      if (spec.transmit()) continue;
      can::Frame f;
      f.id = spec.cob_id;
      f.dlc = spec.bytes();
      std::uint8_t* data = f.data.data();
      for (std::size_t i = 0; i < spec.count; ++i) {
        const pdo::Mapped& m = spec.mapped[i];
        switch (m.field) {
          case pdo::Field::controlword:
            can::put_le(data, controlwords_[m.leg]);
            break;
          case pdo::Field::target:
            can::put_le(data, targets_[m.leg]);
            break;
          case pdo::Field::outputs:
            *data = buckle_powered_ ? io_bit::kBuckle : 0;
            break;
          default:
            break;
        }
        data += m.bits() / 8;
      }
      note(bus_.send(f), true);
    }
  }
  note(bus_.send(sync_frame()), true);
  sync_sent_ = true;
  // One event per change, so a link that stays down is one fault, not one per cycle.
  if (cycle_failed_ != health_.failing) {
    health_.failing = cycle_failed_;
    MasterEvent e;
    e.kind = cycle_failed_ ? EventKind::transport_error : EventKind::transport_restored;
    e.t_s = last_poll_s_;
    e.error = health_.last_error;
    push(e);
  }
  cycle_failed_ = false;
}

void Master::send_nmt(NmtCommand command, std::uint8_t node) noexcept {
  note(bus_.send(nmt_frame(command, node)), true);
}

}  // namespace ankle::canopen
