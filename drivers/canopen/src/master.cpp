#include "ankle/canopen/master.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "ankle/can/bus_load.hpp"
#include "ankle/can/little_endian.hpp"
#include "ankle/canopen/cia401.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/sdo.hpp"

namespace ankle::canopen {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::uint32_t kDeviceTypeDrive = 0x0192;  // CiA 402 in the low word of 0x1000
constexpr std::uint32_t kDeviceTypeIo = 0x0191;     // CiA 401
constexpr std::uint32_t kPdoDisabled = 0x80000000U;
constexpr double kStatusPollS = 0.1;

std::uint32_t mapping(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  return static_cast<std::uint32_t>(index) << 16 | static_cast<std::uint32_t>(sub) << 8 | bits;
}

struct PdoSpec {
  std::uint16_t comm_index = 0;  // 0x1400 + n (RPDO) or 0x1800 + n (TPDO)
  std::uint32_t cob_id = 0;
  std::initializer_list<std::uint32_t> entries;
};

}  // namespace

std::vector<can::CanFilter> receive_filters(const MasterConfig& config) {
  std::vector<can::CanFilter> f;
  auto add = [&f](std::uint32_t id) { f.push_back({id, can::kStandardIdMask}); };
  for (const std::uint8_t node : config.drive_nodes) {
    for (const std::uint32_t base :
         {kEmcyBase, kTpdo1Base, kTpdo2Base, kSdoResponseBase, kHeartbeatBase})
      add(base + node);
  }
  for (const std::uint32_t base : {kEmcyBase, kTpdo1Base, kSdoResponseBase, kHeartbeatBase})
    add(base + config.io_node);
  return f;
}

BootError::BootError(std::uint8_t node, std::string step, std::string object,
                     const std::string& why)
    : std::runtime_error("node " + std::to_string(node) + ": boot step '" + step + "'" +
                         (object.empty() ? "" : " (object " + object + ")") + ": " + why),
      node_(node),
      step_(std::move(step)),
      object_(std::move(object)) {}

BootError::BootError(std::uint8_t node, std::string step, ObjectAddress address, std::error_code ec)
    : BootError(node, std::move(step), to_string(address), ec.message()) {
  address_ = address;
  if (ec.category() == sdo_category()) abort_code_ = static_cast<std::uint32_t>(ec.value());
}

std::string_view to_string(EventKind k) noexcept {
  switch (k) {
    case EventKind::boot_up:
      return "boot_up";
    case EventKind::heartbeat_lost:
      return "heartbeat_lost";
    case EventKind::heartbeat_restored:
      return "heartbeat_restored";
    case EventKind::nmt_state:
      return "nmt_state";
    case EventKind::emcy:
      return "emcy";
    case EventKind::bus_state:
      return "bus_state";
    case EventKind::logged_error:
      return "logged_error";
    case EventKind::transport_error:
      return "transport_error";
    case EventKind::transport_restored:
      return "transport_restored";
  }
  return "unknown";
}

Master::Master(can::Transport& bus, MasterConfig config) : bus_(bus), config_(config) {
  auto frames = can::cia402_csp_frame_set(kDriveCount, true, config_.cycle_hz,
                                          1000.0 / config_.heartbeat_producer_ms);
  if (config_.master_heartbeat_ms > 0)
    frames.push_back({"heartbeat master", 1, 1000.0 / config_.master_heartbeat_ms});
  can::require_bus_load_within(frames, config_.bitrate_bps, config_.max_bus_load);
  bus_load_ = can::worst_case_bus_load(frames, config_.bitrate_bps).fraction;
  nmt_state_.fill(NmtState::pre_operational);
}

int Master::drive_index(std::uint8_t node) const noexcept {
  for (int i = 0; i < kDriveCount; ++i)
    if (config_.drive_nodes[static_cast<std::size_t>(i)] == node) return i;
  return -1;
}

int Master::slot_of(std::uint8_t node) const noexcept {
  if (node == config_.io_node) return kDriveCount;
  return drive_index(node);
}

std::uint8_t Master::node_of(int slot) const noexcept {
  if (slot >= 0 && slot < kDriveCount) return config_.drive_nodes[static_cast<std::size_t>(slot)];
  return config_.io_node;
}

void Master::boot() {
  booting_ = true;
  struct Reset {
    bool& flag;
    ~Reset() { flag = false; }
  } reset{booting_};
  rebooted_.fill(false);
  // First what the nodes still report from before this master (a previous one that died or
  // stalled left them protecting themselves): resetting them below would erase it.
  for (const std::uint8_t node : config_.drive_nodes)
    survey(node);
  survey(config_.io_node);
  for (const std::uint8_t node : config_.drive_nodes)
    boot_node(node, true);
  boot_node(config_.io_node, false);
  const double now = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  last_heartbeat_s_.fill(now);
}

void Master::survey(std::uint8_t node) {
  // One attempt each: a node that is not there yet (or at all) is the boot-up step's to find.
  SdoClientOptions once = config_.sdo;
  once.retries = 0;
  SdoClient sdo(bus_, once, [this](const can::Frame& f) {
    handle(f, std::chrono::duration<double>(Clock::now().time_since_epoch()).count());
  });
  std::vector<std::uint8_t> bytes;
  if (sdo.upload(node, {kIndexErrorRegister, 0}, bytes) || bytes.size() != 1 || bytes[0] == 0)
    return;
  MasterEvent e;
  e.kind = EventKind::logged_error;
  e.node = node;
  e.t_s = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  e.emcy.error_register = bytes[0];
  // The newest entry of the error history: the error code in its low 16 bits.
  if (!sdo.upload(node, {kIndexErrorHistory, 1}, bytes) && bytes.size() == 4)
    e.emcy.error_code = can::get_le<std::uint16_t>(bytes.data());
  push(e);
}

void Master::boot_node(std::uint8_t node, bool is_drive) {
  const int slot = slot_of(node);
  booted_[static_cast<std::size_t>(slot)] = false;
  // Every frame seen while booting still updates the master's view (heartbeats, EMCY).
  auto now_s = [] {
    return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  };
  SdoClient sdo(bus_, config_.sdo, [this, &now_s](const can::Frame& f) { handle(f, now_s()); });

  // 1. Reset communication and wait for the boot-up message.
  send_nmt(NmtCommand::reset_communication, node);
  const auto deadline = Clock::now() + config_.boot_timeout;
  can::Frame f;
  while (!booted_[static_cast<std::size_t>(slot)]) {
    const auto left =
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
    if (left.count() <= 0)
      throw BootError(
          node, "boot-up", "",
          "no boot-up message within " + std::to_string(config_.boot_timeout.count()) + " ms");
    if (bus_.receive(f, left)) continue;
    handle(f, now_s());
  }

  auto step = [&](const char* name, auto&& action) {
    try {
      action();
    } catch (const SdoError& e) {
      throw BootError(node, name, e.address(), e.code());
    }
  };
  // 2. Identity: the profile in the low word of the device type.
  step("identify", [&] {
    const auto type = sdo.read<std::uint32_t>(node, {0x1000, 0});
    const std::uint32_t expected = is_drive ? kDeviceTypeDrive : kDeviceTypeIo;
    if ((type & 0xFFFF) != expected)
      throw BootError(node, "identify", "0x1000:00",
                      "device type " + std::to_string(type & 0xFFFF) + ", expected CiA " +
                          std::to_string(expected == kDeviceTypeDrive ? 402 : 401));
  });
  // 3. Heartbeat producer.
  step("heartbeat", [&] {
    sdo.write<std::uint16_t>(node, {kIndexProducerHeartbeat, 0}, config_.heartbeat_producer_ms);
  });

  // 4. PDOs (docs/can.md), transmission type 1 (every SYNC). Disable, map, enable.
  auto map_pdo = [&](const PdoSpec& p) {
    const auto map_index = static_cast<std::uint16_t>(p.comm_index + 0x200);
    sdo.write<std::uint32_t>(node, {p.comm_index, 1}, p.cob_id | kPdoDisabled);
    sdo.write<std::uint8_t>(node, {map_index, 0}, 0);
    std::uint8_t sub = 1;
    for (const std::uint32_t entry : p.entries)
      sdo.write<std::uint32_t>(node, {map_index, sub++}, entry);
    sdo.write<std::uint8_t>(node, {map_index, 0}, static_cast<std::uint8_t>(p.entries.size()));
    sdo.write<std::uint8_t>(node, {p.comm_index, 2}, 1);
    sdo.write<std::uint32_t>(node, {p.comm_index, 1}, p.cob_id);
  };
  step("pdo-mapping", [&] {
    if (is_drive) {
      map_pdo({0x1400,
               kRpdo1Base + node,
               {mapping(kIndexControlword, 0, 16), mapping(kIndexTargetPosition, 0, 32)}});
      map_pdo({0x1800,
               kTpdo1Base + node,
               {mapping(kIndexStatusword, 0, 16), mapping(kIndexPositionActual, 0, 32)}});
      map_pdo({0x1801,
               kTpdo2Base + node,
               {mapping(kIndexLoadCellForce, 0, 16), mapping(kIndexVelocityActual, 0, 32)}});
    } else {
      map_pdo({0x1400, kRpdo1Base + node, {mapping(kIndexDigitalOutputs, 1, 8)}});
      map_pdo({0x1800, kTpdo1Base + node, {mapping(kIndexDigitalInputs, 1, 8)}});
    }
  });
  if (is_drive) {
    step("mode", [&] {
      sdo.write<std::int8_t>(node, {kIndexModesOfOperation, 0}, kModeCyclicSynchronousPosition);
      sdo.write<std::uint32_t>(node, {0x1006, 0},
                               static_cast<std::uint32_t>(1e6 / config_.cycle_hz));
    });
  }
  // 5. The node watches the master and protects itself when it is gone (docs/can.md): the
  // master's heartbeat consumed, a communication error takes it to pre-operational, drives
  // quick-stop to switch on disabled, the I/O node releases the buckle.
  if (config_.master_heartbeat_ms > 0) {
    step("master-heartbeat", [&] {
      sdo.write<std::uint32_t>(
          node, {kIndexConsumerHeartbeat, 1},
          consumer_heartbeat_entry(config_.master_node, config_.master_heartbeat_consumer_ms));
    });
  }
  step("error-behaviour", [&] {
    sdo.write<std::uint8_t>(node, {kIndexErrorBehaviour, 1},
                            static_cast<std::uint8_t>(ErrorBehaviour::pre_operational));
  });
  if (is_drive) {
    step("loss-reaction", [&] {
      sdo.write<std::int16_t>(node, {kIndexAbortConnectionOption, 0},
                              static_cast<std::int16_t>(AbortConnectionOption::quick_stop));
      sdo.write<std::int16_t>(node, {kIndexQuickStopOption, 0},
                              static_cast<std::int16_t>(QuickStopOption::quick_stop_ramp));
    });
  } else {
    step("error-outputs", [&] {
      sdo.write<std::uint8_t>(node, {kIndexErrorModeOutputs, 1}, io_bit::kBuckle);
      sdo.write<std::uint8_t>(node, {kIndexErrorValueOutputs, 1}, 0);  // buckle released
    });
  }
  // 6. Start and wait for an operational heartbeat.
  send_nmt(NmtCommand::start, node);
  const auto started = Clock::now() + config_.boot_timeout;
  nmt_state_[static_cast<std::size_t>(slot)] = NmtState::pre_operational;
  while (nmt_state_[static_cast<std::size_t>(slot)] != NmtState::operational) {
    const auto left = std::chrono::duration_cast<std::chrono::microseconds>(started - Clock::now());
    if (left.count() <= 0)
      throw BootError(node, "start", "", "no operational heartbeat after NMT start");
    if (bus_.receive(f, left)) continue;
    handle(f, now_s());
  }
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
  last_poll_s_ = now_s;
  const double timeout = config_.heartbeat_timeout_factor * config_.heartbeat_producer_ms * 1e-3;
  for (std::size_t slot = 0; slot <= kDriveCount; ++slot) {
    if (heartbeat_lost_[slot] || now_s - last_heartbeat_s_[slot] <= timeout) continue;
    heartbeat_lost_[slot] = true;
    MasterEvent e;
    e.kind = EventKind::heartbeat_lost;
    e.node = node_of(static_cast<int>(slot));
    e.t_s = now_s;
    push(e);
  }
  produce_heartbeat(now_s);
  for (int i = 0; i < kDriveCount; ++i)
    poll_statusword(i, now_s);
}

void Master::poll_statusword(int drive, double now_s) noexcept {
  const auto s = static_cast<std::size_t>(drive);
  const NmtState state = nmt_state_[s];
  if (booting_ || state == NmtState::operational || state == NmtState::stopped ||
      heartbeat_lost_[s] || now_s < next_status_poll_s_[s])
    return;
  next_status_poll_s_[s] = now_s + kStatusPollS;
  (void)bus_.send(sdo_upload_initiate(config_.drive_nodes[s], {kIndexStatusword, 0}));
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
  if (function == kTpdo1Base && f.dlc >= 1 && node == config_.io_node) {
    io_.strap_closed = (f.data[0] & io_bit::kStrapClosed) != 0;
    io_.stop_pressed = (f.data[0] & io_bit::kStopPressed) != 0;
    ++io_.count;
    return;
  }
  const int d = drive_index(node);
  if (d < 0) return;
  DriveFeedback& fb = drives_[static_cast<std::size_t>(d)];
  if (f.id == kSdoResponseBase + node) {  // the answer to poll_statusword()
    const SdoMessage m = decode_sdo_response(f);
    if (m.kind == SdoMessage::Kind::upload_expedited &&
        m.address == ObjectAddress{kIndexStatusword, 0} && m.length >= 2) {
      fb.statusword = can::get_le<std::uint16_t>(m.data.data());
      ++fb.sdo_status_count;
    }
    return;
  }
  if (f.dlc < 6) return;
  if (function == kTpdo1Base) {
    fb.statusword = can::get_le<std::uint16_t>(f.data.data());
    fb.position_um = can::get_le<std::int32_t>(f.data.data() + 2);
    ++fb.tpdo1_count;
    ++fb.tpdo1_since_sync;
    fb.last_tpdo1_s = now_s;
  } else if (function == kTpdo2Base) {
    fb.force_decinewton = can::get_le<std::int16_t>(f.data.data());
    fb.velocity_um_s = can::get_le<std::int32_t>(f.data.data() + 2);
    ++fb.tpdo2_count;
  }
}

void Master::set_drive_command(int drive, std::uint16_t controlword,
                               std::int32_t target_um) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  controlwords_[static_cast<std::size_t>(drive)] = controlword;
  targets_[static_cast<std::size_t>(drive)] = target_um;
}

void Master::set_drive_target(int drive, std::uint16_t controlword, double target_m) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  // A non-finite target (a failed computation upstream) holds the drive where it is.
  if (!std::isfinite(target_m)) return hold_drive(drive, controlword);
  constexpr double max_um = std::numeric_limits<std::int32_t>::max();
  const double um = std::clamp(target_m * 1e6, -max_um, max_um);
  set_drive_command(drive, controlword, static_cast<std::int32_t>(std::lround(um)));
}

void Master::hold_drive(int drive, std::uint16_t controlword) noexcept {
  if (drive < 0 || drive >= kDriveCount) return;
  set_drive_command(drive, controlword, drives_[static_cast<std::size_t>(drive)].position_um);
}

void Master::send_cycle() noexcept {
  for (int i = 0; i < kDriveCount; ++i) {
    const auto s = static_cast<std::size_t>(i);
    DriveFeedback& fb = drives_[s];
    if (fb.tpdo1_count > 0) fb.missed_cycles = fb.tpdo1_since_sync == 0 ? fb.missed_cycles + 1 : 0;
    fb.tpdo1_since_sync = 0;
    can::Frame f;
    f.id = kRpdo1Base + config_.drive_nodes[s];
    f.dlc = 6;
    can::put_le(f.data.data(), controlwords_[s]);
    can::put_le(f.data.data() + 2, targets_[s]);
    note(bus_.send(f), true);
  }
  can::Frame io;
  io.id = kRpdo1Base + config_.io_node;
  io.dlc = 1;
  io.data[0] = buckle_powered_ ? io_bit::kBuckle : 0;
  note(bus_.send(io), true);
  note(bus_.send(sync_frame()), true);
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
