#include "ankle/sim/sim_device.hpp"

#include <linux/can/error.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

#include "ankle/sim/sim_node.hpp"

namespace ankle::sim {

using canopen::PowerState;
using Access = ObjectDictionary::Access;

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
  double now_s = 0.0;
  std::deque<std::pair<double, can::Frame>> delayed;  ///< (due time, frame)

  [[nodiscard]] double position_m() const noexcept { return servo_.position_m(); }
  [[nodiscard]] double velocity_m_s() const noexcept { return servo_.velocity_m_s(); }

  void fault(std::vector<can::Frame>& out, std::uint16_t code) {
    state = PowerState::fault;
    od().set<std::uint8_t>({0x1001, 0}, 0x03);  // generic + current
    publish();
    if (!silent) out.push_back(canopen::emcy_frame(id(), {code, 0x03, {id(), 0, 0, 0, 0}}));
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
    state = PowerState::switch_on_disabled;
    previous_controlword_ = 0;
    publish();
  }

  void on_sync(std::vector<can::Frame>& out) override {
    // Synchronous TPDOs sample the state at SYNC.
    std::vector<can::Frame> tpdos;
    emit_tpdos(tpdos);
    if (now_s < drop_until_s) tpdos.clear();
    // Delayed frames keep their order; when the delay ends, whatever waits goes out first.
    const bool delaying = now_s < delay_until_s;
    while (!delayed.empty() && (!delaying || delayed.front().first <= now_s)) {
      out.push_back(delayed.front().second);
      delayed.pop_front();
    }
    if (delaying) {
      for (const can::Frame& f : tpdos)
        delayed.emplace_back(now_s + kFrameDelayS, f);
    } else {
      out.insert(out.end(), tpdos.begin(), tpdos.end());
    }

    // Synchronous RPDO data takes effect at SYNC.
    const auto cw = od().get<std::uint16_t>({canopen::kIndexControlword, 0});
    const PowerState before = state;
    state = canopen::next_power_state(state, cw, previous_controlword_);
    previous_controlword_ = cw;
    if (before == PowerState::fault && state != PowerState::fault)
      od().set<std::uint8_t>({0x1001, 0}, 0);
    const double dt = od().get<std::uint32_t>({0x1006, 0}) * 1e-6;
    const bool csp = od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}) ==
                     canopen::kModeCyclicSynchronousPosition;
    od().set<std::int8_t>({0x6061, 0}, od().get<std::int8_t>({canopen::kIndexModesOfOperation, 0}));
    if (state == PowerState::operation_enabled && before != PowerState::operation_enabled) {
      // Enable latches the target to the actual position: no jump.
      od().set<std::int32_t>({canopen::kIndexTargetPosition, 0}, actual_um());
    }
    if (state == PowerState::operation_enabled && csp) {
      // The drive closes its loop on its own encoder, so an encoder jump moves the mechanism.
      servo_.step(
          od().get<std::int32_t>({canopen::kIndexTargetPosition, 0}) * 1e-6 - encoder_offset_m, dt);
    } else if (state == PowerState::quick_stop_active) {
      if (servo_.stop(quick_stop_decel_, dt)) state = PowerState::switch_on_disabled;
    } else {
      servo_.hold();
    }
    publish();
  }

 private:
  [[nodiscard]] std::int32_t actual_um() const noexcept {
    return static_cast<std::int32_t>(std::lround((servo_.position_m() + encoder_offset_m) * 1e6));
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
};

// ---------------------------------------------------------------------------------------
class SimIoNode final : public SimNode {
 public:
  explicit SimIoNode(std::uint8_t id) : SimNode(id, kDeviceTypeIo, "ankle-sim strap/stop I/O") {}
  bool strap_closed = true;
  double stop_until_s = -1.0;
  double now_s = 0.0;
  [[nodiscard]] bool buckle_powered() { return (od().get<std::uint8_t>({0x6200, 1}) & 1) != 0; }

 protected:
  void add_objects() override {
    add_pdo_objects(1, 1);
    od().add_value<std::uint8_t>({0x6000, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({0x6000, 1}, Access::read_only, 0, true);
    od().add_value<std::uint8_t>({0x6200, 0}, Access::read_only, 1);
    od().add_value<std::uint8_t>({0x6200, 1}, Access::read_write, 0, true);
  }
  void on_sync(std::vector<can::Frame>& out) override {
    const bool stop = now_s < stop_until_s;
    od().set<std::uint8_t>({0x6000, 1},
                           static_cast<std::uint8_t>((strap_closed ? 1 : 0) | (stop ? 2 : 0)));
    emit_tpdos(out);
  }
};

// ---------------------------------------------------------------------------------------
SimDevice::SimDevice(SimConfig config)
    : config_(std::move(config)), kinematics_(config_.geometry), rng_(config_.seed) {
  for (std::size_t i = 0; i < 3; ++i)
    drives_[i] = std::make_unique<SimDrive>(config_.drive_nodes[i], config_.servo,
                                            config_.quick_stop_decel_m_s2);
  io_ = std::make_unique<SimIoNode>(config_.io_node);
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

void SimDevice::handle(const can::Frame& frame, std::vector<can::Frame>& out) {
  if (now_s_ < bus_off_until_s_) return;  // the bus is down: nothing gets through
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
    // then loads the legs with well under 150 N (SPEC §6).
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

void SimDevice::advance_to(double now_s, std::vector<can::Frame>& out) {
  now_s_ = now_s;
  for (auto& d : drives_)
    d->now_s = now_s;
  io_->now_s = now_s;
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
  }
  if (now_s < bus_off_until_s_) return;
  for (auto& d : drives_)
    d->advance_to(now_s, out);
  io_->advance_to(now_s, out);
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
  }
}

}  // namespace ankle::sim
