#include "ankle/sim/sim_device.hpp"

#include <linux/can/error.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <string>

#include "ankle/canopen/cia401.hpp"
#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

using canopen::PowerState;
using Access = ObjectDictionary::Access;
namespace error_register = canopen::error_register;

namespace {
constexpr std::uint32_t kDeviceTypeDrive = 0x00020192;  // CiA 402, servo
constexpr std::uint32_t kDeviceTypeIo = 0x00000191;     // CiA 401
constexpr double kGravity = 9.81;
// frame-delay holds a drive's TPDOs back this long (a congested or faulty bus), for 100 ms.
constexpr double kFrameDelayS = 0.025;
}  // namespace

// ---------------------------------------------------------------------------------------
class SimDrive final : public SimNode {
 public:
  SimDrive(std::uint8_t id, const ServoParameters& servo, double quick_stop_decel)
      : SimNode(id, kDeviceTypeDrive, "ankle-sim drive " + std::to_string(id)),
        servo_(servo),
        quick_stop_decel_(quick_stop_decel) {}

  PowerState state = PowerState::not_ready_to_switch_on;
  double force_n = 0.0;  ///< what the load cell reports
  double encoder_offset_m = 0.0;
  // Load-cell faults.
  double spike_until_s = -1.0;
  bool stuck = false;
  double stuck_n = 0.0;
  double noise_sigma_n = 0.0;
  double drop_until_s = -1.0, delay_until_s = -1.0;
  std::deque<std::pair<double, can::Frame>> delayed;  ///< (due time, frame)

  [[nodiscard]] double position_m() const noexcept { return servo_.position_m(); }
  [[nodiscard]] double velocity_m_s() const noexcept { return servo_.velocity_m_s(); }

  void fault(std::vector<can::Frame>& out, std::uint16_t code) {
    state = PowerState::fault;
    publish();
    raise_error(out, code, error_register::kGeneric | error_register::kCurrent, {id(), 0, 0, 0, 0});
  }

  /// The load cell's reading at this SYNC, as the TPDO that follows will carry it.
  void set_force(double n) {
    force_n = n;
    od().set<std::int16_t>(
        {canopen::kIndexLoadCellForce, 0},
        static_cast<std::int16_t>(std::clamp(std::lround(n * 10), -32768L, 32767L)));
  }

  void reboot(std::vector<can::Frame>& out) {
    const double x = servo_.position_m();
    power_on(out);
    servo_.reset(x);  // the mechanism stays where it is
  }

  /// The drive's own loop runs on its own clock: when no SYNC has come for a while (its
  /// master is gone or stalled), it keeps following its last target, or goes on with its
  /// quick stop ramp, by itself. Returns whether it moved.
  bool free_run(double now) {
    const double period = cycle_s();
    if (!(period > 0.0) || now - last_motion_s_ < kFreeRunAfterPeriods * period) return false;
    const bool moving = state == PowerState::operation_enabled ||
                        state == PowerState::quick_stop_active ||
                        state == PowerState::fault_reaction_active || velocity_m_s() != 0.0;
    if (!moving) {
      last_motion_s_ = now;
      return false;
    }
    while (now - last_motion_s_ >= period) {
      move(period);
      last_motion_s_ += period;
    }
    publish();
    return true;
  }

 protected:
  void add_objects() override {
    add_pdo_objects(1, 2);
    od().add_value<std::uint16_t>({canopen::kIndexControlword, 0}, Access::read_write, 0, true);
    od().add_value<std::uint16_t>({canopen::kIndexStatusword, 0}, Access::read_only, 0, true);
    od().add_value<std::int8_t>({canopen::kIndexModesOfOperation, 0}, Access::read_write, 0);
    od().add_value<std::int8_t>({0x6061, 0}, Access::read_only, 0);
    od().add_value<std::int32_t>({canopen::kIndexTargetPosition, 0}, Access::read_write, 0, true);
    od().add_value<std::int32_t>({canopen::kIndexPositionActual, 0}, Access::read_only, 0, true);
    od().add_value<std::int32_t>({canopen::kIndexVelocityActual, 0}, Access::read_only, 0, true);
    od().add_value<std::int16_t>({canopen::kIndexLoadCellForce, 0}, Access::read_only, 0, true);
    // CiA 402 defaults: a lost master is a fault; a quick stop ramps to switch on disabled.
    od().add_value<std::int16_t>({canopen::kIndexAbortConnectionOption, 0}, Access::read_write,
                                 static_cast<std::int16_t>(canopen::AbortConnectionOption::fault));
    od().add_value<std::int16_t>(
        {canopen::kIndexQuickStopOption, 0}, Access::read_write,
        static_cast<std::int16_t>(canopen::QuickStopOption::quick_stop_ramp));
    state = PowerState::switch_on_disabled;
    previous_controlword_ = 0;
    publish();
  }

  void on_sync(std::vector<can::Frame>& out) override {
    // Synchronous TPDOs sample the state at SYNC.
    std::vector<can::Frame> tpdos;
    emit_tpdos(tpdos);
    const double now = now_s();
    if (now < drop_until_s) tpdos.clear();
    // Delayed frames keep their order; when the delay ends, whatever waits goes out first.
    const bool delaying = now < delay_until_s;
    while (!delayed.empty() && (!delaying || delayed.front().first <= now)) {
      out.push_back(delayed.front().second);
      delayed.pop_front();
    }
    if (delaying) {
      for (const can::Frame& f : tpdos)
        delayed.emplace_back(now + kFrameDelayS, f);
    } else {
      out.insert(out.end(), tpdos.begin(), tpdos.end());
    }

    // Synchronous RPDO data takes effect at SYNC.
    const auto cw = od().get<std::uint16_t>({canopen::kIndexControlword, 0});
    const PowerState before = state;
    if (state != PowerState::fault_reaction_active)  // it ends by itself, at rest
      state = canopen::next_power_state(state, cw, previous_controlword_);
    previous_controlword_ = cw;
    if (before == PowerState::fault && state != PowerState::fault)
      clear_error(out, error_register::kGeneric | error_register::kCurrent);
    if (before == PowerState::operation_enabled && state == PowerState::quick_stop_active)
      begin_quick_stop("quick stop commanded");
    od().set<std::int8_t>({0x6061, 0}, od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}));
    if (state == PowerState::operation_enabled && before != PowerState::operation_enabled) {
      // Enable latches the target to the actual position: no jump.
      od().set<std::int32_t>({canopen::kIndexTargetPosition, 0}, actual_um());
    }
    move(cycle_s());
    last_motion_s_ = now;
    publish();
  }

  std::array<std::uint8_t, 5> on_master_lost() override {
    using canopen::AbortConnectionOption;
    const auto option = static_cast<AbortConnectionOption>(
        od().get<std::int16_t>({canopen::kIndexAbortConnectionOption, 0}));
    const bool enabled = state == PowerState::operation_enabled;
    const bool powered =
        state == PowerState::ready_to_switch_on || state == PowerState::switched_on;
    switch (option) {
      case AbortConnectionOption::quick_stop:
        if (enabled) {
          state = PowerState::quick_stop_active;
          begin_quick_stop("quick stop (0x6007 = 3)");
        } else if (powered) {
          state = PowerState::switch_on_disabled;
          report("switch on disabled (0x6007 = 3, it was not moving)");
        }
        break;
      case AbortConnectionOption::disable_voltage:
        if (enabled || powered || state == PowerState::quick_stop_active) {
          state = PowerState::switch_on_disabled;
          servo_.hold();
          report("switch on disabled (0x6007 = 2)");
        }
        break;
      case AbortConnectionOption::fault:
        if (enabled || state == PowerState::quick_stop_active) {
          state = PowerState::fault_reaction_active;
          quick_stop_since_s_ = now_s();
          ramping_ = true;
          report("fault reaction: stops along its ramp, then fault (0x6007 = 1)");
        } else if (powered) {
          state = PowerState::fault;
          report("fault (0x6007 = 1)");
        }
        break;
      default:
        report("no reaction (0x6007 = 0): keeps following its last target");
        break;
    }
    publish();
    const auto sw = od().get<std::uint16_t>({canopen::kIndexStatusword, 0});
    // The EMCY's manufacturer bytes carry the statusword after the reaction: with the master
    // gone there is no SYNC and so no TPDO to show it.
    return {static_cast<std::uint8_t>(sw), static_cast<std::uint8_t>(sw >> 8), 0, 0, 0};
  }

 private:
  static constexpr double kFreeRunAfterPeriods = 10.0;

  [[nodiscard]] double cycle_s() const { return od().get<std::uint32_t>({0x1006, 0}) * 1e-6; }
  [[nodiscard]] std::int16_t quick_stop_option() const {
    return od().get<std::int16_t>({canopen::kIndexQuickStopOption, 0});
  }
  [[nodiscard]] std::int32_t actual_um() const noexcept {
    return static_cast<std::int32_t>(std::lround((servo_.position_m() + encoder_offset_m) * 1e6));
  }
  void begin_quick_stop(const char* why) {
    quick_stop_since_s_ = now_s();
    const std::int16_t option = quick_stop_option();
    if (option == static_cast<std::int16_t>(canopen::QuickStopOption::disable)) {
      state = PowerState::switch_on_disabled;
      servo_.hold();
      report(std::string(why) + ": switch on disabled at once (0x605A = 0)");
      return;
    }
    ramping_ = true;
    char text[96];
    std::snprintf(text, sizeof text, ": ramping down at %.2f m/s^2 from %.1f mm/s (0x605A = %d)",
                  quick_stop_decel_, std::abs(velocity_m_s()) * 1e3, option);
    report(why + std::string(text));
  }
  /// One step of the drive's own loop: CSP following, or the stop ramp until at rest.
  void move(double dt) {
    const bool csp = od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}) ==
                     canopen::kModeCyclicSynchronousPosition;
    if (state == PowerState::operation_enabled && csp) {
      // The drive closes its loop on its own encoder, so an encoder jump moves the mechanism.
      servo_.step(
          od().get<std::int32_t>({canopen::kIndexTargetPosition, 0}) * 1e-6 - encoder_offset_m, dt);
      return;
    }
    const bool stopping =
        state == PowerState::quick_stop_active || state == PowerState::fault_reaction_active;
    if (!stopping || !ramping_) {
      servo_.hold();
      return;
    }
    if (!servo_.stop(quick_stop_decel_, dt)) return;
    ramping_ = false;
    const std::string after =
        " after " + std::to_string(std::lround((now_s() - quick_stop_since_s_) * 1e3)) + " ms";
    if (state == PowerState::fault_reaction_active) {
      state = PowerState::fault;
      report("at rest" + after + ": fault");
    } else if (holds_in_quick_stop()) {
      report("at rest" + after +
             ": holds in quick stop active (0x605A = " + std::to_string(quick_stop_option()) + ")");
    } else {
      state = PowerState::switch_on_disabled;
      report("at rest" + after + ": switch on disabled");
    }
  }
  /// 0x605A 5..8: the drive stays in quick stop active once at rest.
  [[nodiscard]] bool holds_in_quick_stop() const {
    const std::int16_t option = quick_stop_option();
    return option >= 5 && option <= 8;
  }
  void publish() {
    od().set<std::uint16_t>({canopen::kIndexStatusword, 0}, canopen::statusword_of(state));
    od().set<std::int32_t>({canopen::kIndexPositionActual, 0}, actual_um());
    od().set<std::int32_t>({canopen::kIndexVelocityActual, 0},
                           static_cast<std::int32_t>(std::lround(servo_.velocity_m_s() * 1e6)));
    set_force(force_n);
  }

  ServoModel servo_;
  double quick_stop_decel_;
  std::uint16_t previous_controlword_ = 0;
  double last_motion_s_ = 0.0;
  double quick_stop_since_s_ = 0.0;
  bool ramping_ = false;  ///< a quick stop or fault reaction not yet at rest
};

// ---------------------------------------------------------------------------------------
class SimIoNode final : public SimNode {
 public:
  explicit SimIoNode(std::uint8_t id) : SimNode(id, kDeviceTypeIo, "ankle-sim strap/stop I/O") {}
  bool strap_closed = true;
  double stop_until_s = -1.0;
  [[nodiscard]] bool buckle_powered() const {
    return (od().get<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}) &
            canopen::io_bit::kBuckle) != 0;
  }

 protected:
  void add_objects() override {
    add_pdo_objects(1, 1);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalInputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalInputs, 1}, Access::read_only, 0, true);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}, Access::read_write, 0, true);
    // Outputs keep their value on a communication error until the master says otherwise:
    // left so, the buckle would stay locked on the foot of a patient whose master is gone.
    od().add_value<std::uint8_t>({canopen::kIndexErrorModeOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexErrorModeOutputs, 1}, Access::read_write, 0);
    od().add_value<std::uint8_t>({canopen::kIndexErrorValueOutputs, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({canopen::kIndexErrorValueOutputs, 1}, Access::read_write, 0);
  }
  void on_sync(std::vector<can::Frame>& out) override {
    const bool stop = now_s() < stop_until_s;
    od().set<std::uint8_t>(
        {canopen::kIndexDigitalInputs, 1},
        static_cast<std::uint8_t>((strap_closed ? canopen::io_bit::kStrapClosed : 0) |
                                  (stop ? canopen::io_bit::kStopPressed : 0)));
    emit_tpdos(out);
  }
  std::array<std::uint8_t, 5> on_master_lost() override {
    const auto mode = od().get<std::uint8_t>({canopen::kIndexErrorModeOutputs, 1});
    const auto value = od().get<std::uint8_t>({canopen::kIndexErrorValueOutputs, 1});
    const auto before = od().get<std::uint8_t>({canopen::kIndexDigitalOutputs, 1});
    const auto after = static_cast<std::uint8_t>((before & ~mode) | (value & mode));
    od().set<std::uint8_t>({canopen::kIndexDigitalOutputs, 1}, after);
    const std::string objects =
        " (0x6206:01 = " + std::to_string(mode) + ", 0x6207:01 = " + std::to_string(value) + ")";
    if ((before & canopen::io_bit::kBuckle) && !(after & canopen::io_bit::kBuckle))
      report("buckle released: outputs to their error values" + objects);
    else if (after & canopen::io_bit::kBuckle)
      report("buckle stays powered: the strap stays locked" + objects);
    else
      report("buckle was already released" + objects);
    // The EMCY's manufacturer bytes carry the outputs after the reaction.
    return {after, 0, 0, 0, 0};
  }
};

// ---------------------------------------------------------------------------------------
SimDevice::SimDevice(SimConfig config)
    : config_(std::move(config)), kinematics_(config_.geometry), rng_(config_.seed) {
  for (std::size_t i = 0; i < 3; ++i)
    drives_[i] = std::make_unique<SimDrive>(config_.drive_nodes[i], config_.servo,
                                            config_.quick_stop_decel_m_s2);
  io_ = std::make_unique<SimIoNode>(config_.io_node);
  for (const RefusedWrite& r : config_.refused_writes)
    for (SimNode* node : nodes())
      if (node->id() == r.node) node->refuse_write(r);
}

std::array<SimNode*, 4> SimDevice::nodes() const noexcept {
  return {drives_[0].get(), drives_[1].get(), drives_[2].get(), io_.get()};
}

void SimDevice::set_reaction_sink(const ReactionSink& sink) {
  sink_ = sink;
  for (SimNode* node : nodes())
    node->set_reaction_sink(sink);
}

SimDevice::~SimDevice() = default;

void SimDevice::power_on(std::vector<can::Frame>& out) {
  for (auto& d : drives_)
    d->power_on(out);
  io_->power_on(out);
}

double SimDevice::leg_displacement_m(int leg) const noexcept {
  return drives_[static_cast<std::size_t>(leg)]->position_m();
}
PowerState SimDevice::drive_state(int leg) const noexcept {
  return drives_[static_cast<std::size_t>(leg)]->state;
}
bool SimDevice::buckle_powered() const noexcept {
  return io_->buckle_powered();
}

void SimDevice::inject(const FaultSpec& fault) {
  pending_.push_back(fault);
}

bool SimDevice::watching_master() const noexcept {
  for (const SimNode* node : nodes())
    if (!node->watching_master()) return false;
  return true;
}

canopen::NmtState SimDevice::nmt_state(int slot) const noexcept {
  return nodes()[static_cast<std::size_t>(slot)]->nmt_state();
}

std::uint8_t SimDevice::error_register(int slot) const noexcept {
  return nodes()[static_cast<std::size_t>(slot)]->od().get<std::uint8_t>(
      {canopen::kIndexErrorRegister, 0});
}

void SimDevice::handle(const can::Frame& frame, std::vector<can::Frame>& out) {
  if (now_s_ < bus_off_until_s_) return;     // the bus is down: nothing gets through
  if (now_s_ < master_cut_until_s_) return;  // master-loss: nothing of the master's arrives
  if (frame.id == canopen::kSyncId && !frame.extended && !frame.remote && !frame.error) {
    on_sync(out);
    return;
  }
  for (auto& d : drives_)
    d->handle(frame, out);
  io_->handle(frame, out);
}

void SimDevice::on_sync(std::vector<can::Frame>& out) {
  ++syncs_;
  const double dt = drives_[0]->od().get<std::uint32_t>({0x1006, 0}) * 1e-6;
  update_mechanism(dt);
  last_mechanism_s_ = now_s_;
  const can::Frame sync = canopen::sync_frame();
  for (auto& d : drives_)
    d->handle(sync, out);
  io_->handle(sync, out);
}

void SimDevice::update_mechanism(double dt_s) {
  core::Vec3 d;
  for (int i = 0; i < 3; ++i)
    d[i] = drives_[static_cast<std::size_t>(i)]->position_m();
  core::FkOptions options;
  options.initial_guess = pose_;
  const core::FkResult fk = kinematics_.forward(d, options);
  if (fk.ok()) {
    previous_pose_ = pose_;
    pose_ = fk.pose;
  }
  const core::Pose rate =
      dt_s > 0 ? core::Pose((pose_ - previous_pose_) / dt_s) : core::Pose::Zero();

  // Generalised torques on (α, β, γ) from the patient: stiffness rising near the ROM ends,
  // damping, gravity of foot and platform at the ankle centre, and a spasm if one is active.
  const PatientParameters& p = config_.patient;
  core::Vec3 torque;
  for (int axis = 0; axis < 3; ++axis) {
    const double q = pose_[axis];
    const double end = q >= 0 ? p.rom.positive_rad(axis) : p.rom.negative_rad(axis);
    const double into_margin =
        std::max(0.0, std::abs(q) - (end - p.rom_margin_rad)) / p.rom_margin_rad;
    // Four times as stiff at the ROM end: the paper preset (2.2° short of the default end)
    // then loads the legs with well under 150 N (docs/safety.md).
    const double stiffness = p.stiffness_nm_rad * (1.0 + 3.0 * into_margin * into_margin);
    torque[axis] = -stiffness * q - p.damping_nms_rad * rate[axis];
  }
  const double h = 1e-6;
  for (int axis = 0; axis < 3; ++axis) {  // τ = −∂U/∂q, U = m g z_ankle(q)
    core::Pose plus = pose_, minus = pose_;
    plus[axis] += h;
    minus[axis] -= h;
    const double dz = (kinematics_.inverse(plus).ankle_center_m.z() -
                       kinematics_.inverse(minus).ankle_center_m.z()) /
                      (2 * h);
    torque[axis] -= p.mass_kg * kGravity * dz;
  }
  if (spasm_since_s_ >= 0.0) {
    // A spasm pushes against the motion with a torque that ramps up (60 N·m/s, up to 60 N·m).
    torque[spasm_axis_] += spasm_direction_ * std::min(60.0, 60.0 * (now_s_ - spasm_since_s_));
  }
  // Static equilibrium of the platform: Jᵀ f + τ = 0 → f = −J⁻ᵀ τ.
  core::Mat3 jacobian;
  (void)kinematics_.inverse(pose_, jacobian);
  const core::Vec3 f = -jacobian.transpose().partialPivLu().solve(torque);
  std::normal_distribution<double> unit_noise(0.0, 1.0);
  for (std::size_t i = 0; i < 3; ++i) {
    SimDrive& drive = *drives_[i];
    forces_n_[i] = f[static_cast<Eigen::Index>(i)];
    double reported = forces_n_[i];
    if (now_s_ < drive.spike_until_s) reported += 400.0;
    if (drive.noise_sigma_n > 0.0) reported += drive.noise_sigma_n * unit_noise(rng_);
    if (drive.stuck) reported = drive.stuck_n;
    drive.set_force(reported);
  }
}

void SimDevice::set_clock(double now_s) noexcept {
  now_s_ = now_s;
  for (SimNode* node : nodes())
    node->set_clock(now_s);
}

void SimDevice::advance_to(double now_s, std::vector<can::Frame>& out) {
  now_s_ = now_s;
  // Faults due now, in time order.
  std::stable_sort(pending_.begin(), pending_.end(),
                   [](const FaultSpec& a, const FaultSpec& b) { return a.at_s < b.at_s; });
  while (!pending_.empty() && pending_.front().at_s <= now_s) {
    apply(pending_.front(), out);
    pending_.erase(pending_.begin());
  }
  if (bus_off_until_s_ > 0 && now_s >= bus_off_until_s_) {
    bus_off_until_s_ = -1.0;
    can::Frame restarted;
    restarted.error = true;
    restarted.id = CAN_ERR_RESTARTED;
    restarted.dlc = 8;
    out.push_back(restarted);
    // The EMCYs the nodes' controllers kept retrying while nobody acknowledged them.
    out.insert(out.end(), held_.begin(), held_.end());
    held_.clear();
  }
  // The nodes' own clocks run on while the bus is off: their watch on the master times out
  // and they react, but what they send is lost (their EMCYs arrive once the bus is back).
  const bool bus_off = now_s < bus_off_until_s_;
  std::vector<can::Frame>& sent = bus_off ? lost_ : out;
  bool moved = false;
  for (auto& d : drives_) {
    d->advance_to(now_s, sent);
    moved = d->free_run(now_s) || moved;
  }
  io_->advance_to(now_s, sent);
  if (bus_off) {
    for (const can::Frame& f : lost_)
      if (canopen::decode_emcy(f)) held_.push_back(f);
    lost_.clear();
  }
  if (moved) {
    update_mechanism(now_s - last_mechanism_s_);
    last_mechanism_s_ = now_s;
  }
}

void SimDevice::apply(const FaultSpec& f, std::vector<can::Frame>& out) {
  SimDrive& drive = *drives_[static_cast<std::size_t>(std::clamp<int>(f.node, 1, 3) - 1)];
  switch (f.kind) {
    case FaultKind::drive_fault:
      drive.fault(out, 0x2310);
      break;  // continuous over-current
    case FaultKind::heartbeat_loss:
      drive.silent = true;
      break;
    case FaultKind::node_reboot:
      drive.reboot(out);
      break;
    case FaultKind::bus_off: {
      can::Frame e;
      e.error = true;
      e.id = CAN_ERR_BUSOFF;
      e.dlc = 8;
      out.push_back(e);
      bus_off_until_s_ = now_s_ + 0.2;
      break;
    }
    case FaultKind::frame_drop:
      drive.drop_until_s = now_s_ + 0.1;
      break;
    case FaultKind::frame_delay:
      drive.delay_until_s = now_s_ + 0.1;
      break;
    case FaultKind::load_spike:
      drive.spike_until_s = now_s_ + 0.02;
      break;  // +400 N for 20 ms
    case FaultKind::load_stuck:
      drive.stuck = true;
      drive.stuck_n = drive.force_n;
      break;
    case FaultKind::load_noise:
      drive.noise_sigma_n = 40.0;
      break;
    case FaultKind::encoder_jump:
      drive.encoder_offset_m += 0.005;
      break;  // +5 mm
    case FaultKind::spasm: {
      const core::Pose rate = pose_ - previous_pose_;
      spasm_axis_ = 0;
      for (int a = 1; a < 3; ++a)
        if (std::abs(rate[a]) > std::abs(rate[spasm_axis_])) spasm_axis_ = a;
      const double moving = rate[spasm_axis_] != 0.0 ? rate[spasm_axis_] : pose_[spasm_axis_];
      spasm_direction_ = moving > 0 ? -1.0 : 1.0;  // against the motion
      spasm_since_s_ = now_s_;
      break;
    }
    case FaultKind::stop_button:
      io_->stop_until_s = now_s_ + 0.5;
      break;
    case FaultKind::strap_open:
      io_->strap_closed = false;
      break;
    case FaultKind::master_loss:
      master_cut_until_s_ = now_s_ + kMasterLossS;
      if (sink_)
        sink_({now_s_, 0,
               "master-loss: the nodes hear nothing from the master for " +
                   std::to_string(kMasterLossS) + " s"});
      break;
  }
}

}  // namespace ankle::sim
