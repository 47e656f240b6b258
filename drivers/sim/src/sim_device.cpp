#include "ankle/sim/sim_device.hpp"

#include <linux/can/error.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <stdexcept>
#include <string>

#include "ankle/canopen/cia401.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/sim/sim_node.hpp"
#include "sim_drive.hpp"
#include "sim_force_node.hpp"
#include "sim_io_node.hpp"

namespace ankle::sim {

namespace {
constexpr double kGravity = 9.81;
// How long lifting a foot out of the device (or setting it in) takes: its load on the legs fades
// over this, so that the strap opening is not a step in their forces (a force-rate fault).
constexpr double kFootRemovalS = 1.0;

/// The largest s in [0, 1] with |f_passive + s·f_effort| ≤ max_n on every leg (0 where the
/// passive load alone is beyond it: the effort then adds nothing).
double deliverable_share(const core::Vec3& f_passive, const core::Vec3& f_effort,
                         double max_n) noexcept {
  double s = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (f_effort[i] == 0.0) continue;
    const double bound = std::copysign(max_n, f_effort[i]);
    s = std::min(s, (bound - f_passive[i]) / f_effort[i]);
  }
  return std::clamp(s, 0.0, 1.0);
}

}  // namespace

void describe(SimConfig& config, const canopen::BusDescription& bus) {
  canopen::validate(bus);
  config.identities.clear();
  // The forces are where the simulator has them: the drive's 0x2100 or the load-cell node's
  // 0x7130:01–03, i16 in 0.1 N.
  for (int leg = 0; leg < 3; ++leg) {
    const canopen::DriveDescription& d = bus.legs[static_cast<std::size_t>(leg)];
    const bool own = d.force.node == 0 || d.force.node == d.node;
    const canopen::ObjectAddress where =
        own ? canopen::ObjectAddress{canopen::kIndexLoadCellForce, 0}
            : canopen::ObjectAddress{SimForceNode::kIndexForces,
                                     static_cast<std::uint8_t>(leg + 1)};
    if (d.force.object != where || d.force.type != canopen::WireType::i16 ||
        d.force.newton_per_unit != 0.1)
      throw std::invalid_argument("leg" + std::to_string(leg + 1) +
                                  ": the simulator reads this leg's force as i16 in 0.1 N at " +
                                  canopen::to_string(where) + ", not as the description says");
    if (d.effort && (d.effort->object != canopen::ObjectAddress{canopen::kIndexTorqueActual, 0} ||
                     d.effort->type != canopen::WireType::i16 ||
                     d.effort->newton_per_unit != SimDrive::kEffortNewtonPerUnit))
      throw std::invalid_argument("leg" + std::to_string(leg + 1) +
                                  ": the simulated drive's effort is 0x6077, i16, 1 N a unit");
  }
  const auto identify = [&config](std::uint8_t node, const canopen::ExpectedIdentity& id) {
    if (id.vendor_id && id.product_code)
      config.identities.push_back({node, *id.vendor_id, *id.product_code, id.revision_min});
  };
  for (std::size_t i = 0; i < 3; ++i) {
    config.drive_nodes[i] = bus.legs[i].node;
    config.drive_units[i] = bus.legs[i].units;
    config.absolute_encoders[i] = bus.legs[i].absolute_encoder;
    identify(bus.legs[i].node, bus.legs[i].identity);
  }
  config.io_node = bus.strap_io.node;
  identify(bus.strap_io.node, bus.strap_io.identity);
  config.force_node = bus.force_node ? bus.force_node->node : 0;
  if (bus.force_node) identify(bus.force_node->node, bus.force_node->identity);
}

SimDevice::SimDevice(SimConfig config)
    : config_(std::move(config)),
      kinematics_(config_.geometry),
      rng_(config_.seed),
      encoder_rng_(config_.seed ^ 0x656E636F64657273ULL),
      effort_(config_.patient.effort, config_.patient.effort_rest_s) {
  stiffness_n_per_mm_ = sim::drive_stiffness_n_per_mm(config_);
  if (!(stiffness_n_per_mm_ >= 0.0))
    throw std::invalid_argument("drive_stiffness_n_mm: must not be negative");
  if (!(config_.max_leg_force_n > 0.0))
    throw std::invalid_argument("max_leg_force_n: must be positive");
  for (std::size_t i = 0; i < 3; ++i) {
    drives_[i] = std::make_unique<SimDrive>(
        config_.drive_nodes[i], config_.servo, config_.quick_stop_decel_m_s2, config_.leg_travel,
        config_.drive_units[i], config_.homing_sensors[i], config_.absolute_encoders[i]);
    drives_[i]->stiffness_n_per_m = stiffness_n_per_mm_ * 1e3;
  }
  io_ = std::make_unique<SimIoNode>(config_.io_node);
  if (config_.force_node != 0) force_ = std::make_unique<SimForceNode>(config_.force_node);
  const auto all = nodes();
  for (const std::uint8_t absent : config_.absent_nodes) {
    const auto it = std::find_if(all.begin(), all.end(),
                                 [absent](const SimNode* n) { return n->id() == absent; });
    if (it == all.end())
      throw std::invalid_argument(
          "absent node " + std::to_string(absent) + " is none of the simulated nodes (drives " +
          std::to_string(config_.drive_nodes[0]) + ", " + std::to_string(config_.drive_nodes[1]) +
          ", " + std::to_string(config_.drive_nodes[2]) + ", I/O node " +
          std::to_string(config_.io_node) + ")");
    present_[static_cast<std::size_t>(it - all.begin())] = false;
  }
  for (std::size_t slot = 0; slot < all.size(); ++slot)
    if (present_[slot]) simulated_.push_back(all[slot]);
  if (force_) simulated_.push_back(force_.get());
  for (const RefusedWrite& r : config_.refused_writes)
    for (SimNode* node : simulated_)
      if (node->id() == r.node) node->refuse_write(r);
  for (const NodeQuirks& q : config_.quirks) {
    const auto it =
        std::find_if(all.begin(), all.end(), [&q](const SimNode* n) { return n->id() == q.node; });
    if (it == all.end())
      throw std::invalid_argument("quirks for node " + std::to_string(q.node) +
                                  ", which the device does not have");
    (*it)->set_quirks(q);
  }
  for (const SimIdentity& id : config_.identities) {
    const auto it = std::find_if(all.begin(), all.end(),
                                 [&id](const SimNode* n) { return n->id() == id.node; });
    SimNode* node = it != all.end()                     ? *it
                    : force_ && force_->id() == id.node ? force_.get()
                                                        : nullptr;
    if (node == nullptr)
      throw std::invalid_argument("identity for node " + std::to_string(id.node) +
                                  ", which the device does not have");
    node->set_identity(id);
  }
}

double drive_stiffness_n_per_mm(const SimConfig& config) {
  return config.drive_stiffness_n_per_mm.value_or(
      PatientEffort(config.patient.effort).any() ? kDefaultDriveStiffnessNPerMm : 0.0);
}

std::array<SimNode*, 4> SimDevice::nodes() const noexcept {
  return {drives_[0].get(), drives_[1].get(), drives_[2].get(), io_.get()};
}

void SimDevice::set_reaction_sink(const ReactionSink& sink) {
  sink_ = sink;
  for (SimNode* node : simulated_)
    node->set_reaction_sink(sink);
}

SimDevice::~SimDevice() = default;

void SimDevice::power_on(std::vector<can::Frame>& out) {
  for (SimNode* node : simulated_)
    node->power_on(out);
  for (std::size_t leg = 0; leg < drives_.size(); ++leg)
    if (present_[leg]) draw_encoder_offset(leg);
}

void SimDevice::draw_encoder_offset(std::size_t leg) {
  SimDrive& drive = *drives_[leg];
  if (drive.absolute_encoder()) {
    drive.set_encoder_offset(0.0);
    return;
  }
  const double max = config_.max_encoder_offset_m;
  drive.set_encoder_offset(std::uniform_real_distribution<double>(-max, max)(encoder_rng_));
  if (sink_) {
    char text[128];
    std::snprintf(
        text, sizeof text,
        "incremental encoder: reads %+.3f mm off the leg's length until homed (seed %llu)",
        drive.encoder_offset_m * 1e3, static_cast<unsigned long long>(config_.seed));
    sink_({now_s_, drive.id(), text});
  }
}

double SimDevice::encoder_error_m(int leg) const noexcept {
  return drives_[static_cast<std::size_t>(leg)]->encoder_offset_m;
}

void SimDevice::set_switches_work(int leg, bool work) noexcept {
  drives_[static_cast<std::size_t>(leg)]->sensors.switches_work = work;
}

void SimDevice::set_obstacle(int leg, double force_n) noexcept {
  obstacle_n_[static_cast<std::size_t>(leg)] = force_n;
  obstacle_since_s_[static_cast<std::size_t>(leg)] = now_s_;
}

void SimDevice::set_strap_closed(bool closed) noexcept {
  io_->strap_closed = closed;
}

const SimNode* SimDevice::force_node() const noexcept {
  return force_.get();
}

double SimDevice::leg_displacement_m(int leg) const noexcept {
  return drives_[static_cast<std::size_t>(leg)]->position_m();
}
canopen::PowerState SimDevice::drive_state(int leg) const noexcept {
  return drives_[static_cast<std::size_t>(leg)]->state;
}
bool SimDevice::buckle_powered() const noexcept {
  return io_->buckle_powered();
}

void SimDevice::inject(const FaultSpec& fault) {
  pending_.push_back(fault);
}

bool SimDevice::watching_master() const noexcept {
  for (const SimNode* node : simulated_)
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
  // A SYNC moves the mechanism to now before the nodes see it.
  if (is_sync(frame)) on_sync();
  for (SimNode* node : simulated_)
    node->handle(frame, out);
}

bool SimDevice::is_sync(const can::Frame& frame) const noexcept {
  return std::any_of(simulated_.begin(), simulated_.end(),
                     [&frame](const SimNode* n) { return n->is_sync(frame); });
}

void SimDevice::set_lone_sync(bool lone) noexcept {
  for (const auto& drive : drives_)
    if (drive) drive->set_lone_sync(lone);
}

void SimDevice::on_sync() {
  ++syncs_;
  double dt = 0.0;
  for (std::size_t i = 0; i < drives_.size() && dt == 0.0; ++i)
    if (present_[i]) dt = drives_[i]->cycle_s();
  update_mechanism(dt);
  last_mechanism_s_ = now_s_;
}

core::RomLimits PatientParameters::default_end_of_range(const core::RomLimits& device_rom) {
  core::RomLimits end = device_rom;
  for (const core::RomField& f : core::kRomFields)
    end.*f.member = std::max(core::deg_to_rad(1.0), device_rom.*f.member - core::deg_to_rad(1.0));
  return end;
}

double PatientParameters::passive_torque_nm(double q, double positive_end,
                                            double negative_end) const noexcept {
  const double end = q >= 0 ? positive_end : negative_end;
  const double x = (std::abs(q) - end) / end_width_rad;
  // e^x up to the end and a little past it, then straight on with that slope, so a pose far
  // beyond the end (a fault) gives a large, finite torque.
  constexpr double bend = 2.0;
  const double rise = x <= bend ? std::exp(x) : std::exp(bend) * (1.0 + (x - bend));
  const double at_zero = std::exp(-end / end_width_rad);
  // The rise's height makes the whole resistance end_torque_nm at the end.
  const double height = std::max(0.0, end_torque_nm - stiffness_nm_rad * end);
  return -std::copysign(stiffness_nm_rad * std::abs(q) + height * (rise - at_zero), q);
}

void SimDevice::update_mechanism(double dt_s) {
  core::Vec3 d;
  for (int i = 0; i < 3; ++i)
    d[i] = drives_[static_cast<std::size_t>(i)]->position_m();
  core::FkOptions options;
  options.initial_guess = pose_;
  options.stroke = config_.leg_travel;
  const core::FkResult fk = kinematics_.forward(d, options);
  if (fk.ok()) {
    previous_pose_ = pose_;
    pose_ = fk.pose;
  }
  // The foot's rate from the legs' velocities (ḋ = J q̇): differenced over a SYNC's period, a
  // gap held through a late SYNC was a foot 36 times as fast (docs/can.md).
  core::Mat3 jacobian;
  (void)kinematics_.inverse(pose_, jacobian);
  core::Vec3 leg_rate;
  for (int i = 0; i < 3; ++i)
    leg_rate[i] = drives_[static_cast<std::size_t>(i)]->velocity_m_s();
  core::Pose rate = jacobian.partialPivLu().solve(leg_rate);
  if (!rate.allFinite()) rate.setZero();

  // Generalised torques on (α, β, γ) from the patient: stiffness rising towards the ends of
  // the passive range, damping, gravity of foot and platform at the ankle centre, and a spasm
  // if one is active.
  // With the strap open the foot is taken out of the device (homing wants it empty): its
  // load fades over kFootRemovalS, leaving the platform's weight alone.
  const PatientParameters& p = config_.patient;
  const double foot_target = io_->strap_closed ? 1.0 : 0.0;
  if (foot_share_ < 0.0) foot_share_ = foot_target;
  const double fade = dt_s > 0 ? dt_s / kFootRemovalS : 1.0;
  foot_share_ += std::clamp(foot_target - foot_share_, -fade, fade);
  const bool foot_in = foot_share_ > 0.0;
  core::Vec3 torque = core::Vec3::Zero();
  for (int axis = 0; axis < 3 && foot_in; ++axis)
    torque[axis] =
        foot_share_ * (p.passive_torque_nm(pose_[axis], p.end_of_range.positive_rad(axis),
                                           p.end_of_range.negative_rad(axis)) -
                       p.damping_nms_rad * rate[axis]);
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
  if (spasm_since_s_ >= 0.0 && foot_in) {
    // A spasm pushes against the motion with a torque that ramps up (60 N·m/s, up to 60 N·m).
    torque[spasm_axis_] +=
        foot_share_ * spasm_direction_ * std::min(60.0, 60.0 * (now_s_ - spasm_since_s_));
  }
  // Static equilibrium of the platform: Jᵀ f + τ = 0 → f = −J⁻ᵀ τ, the voluntary effort's
  // share scaled down where the legs could not hold it all.
  const auto lu = jacobian.transpose().partialPivLu();
  const core::Vec3 f_passive = -lu.solve(torque);
  core::Vec3 asked = core::Vec3::Zero();
  if (effort_.any() && foot_in) {
    const std::array<double, 3> e = effort_.torque_nm(now_s_);
    asked = foot_share_ * core::Vec3(e[0], e[1], e[2]);
  }
  const core::Vec3 f_effort = -lu.solve(asked);
  const double share = deliverable_share(f_passive, f_effort, config_.max_leg_force_n);
  effort_nm_ = share * asked;
  const core::Vec3 f = f_passive + share * f_effort;
  std::normal_distribution<double> unit_noise(0.0, 1.0);
  for (std::size_t i = 0; i < 3; ++i) {
    SimDrive& drive = *drives_[i];
    forces_n_[i] = f[static_cast<Eigen::Index>(i)] +
                   std::min(obstacle_n_[i], kObstacleRiseNPerS * (now_s_ - obstacle_since_s_[i]));
    double reported = forces_n_[i];
    if (now_s_ < drive.spike_until_s) reported += 400.0;
    reported += config_.load_cell_noise_n * unit_noise(rng_);
    if (drive.noise_sigma_n > 0.0) reported += drive.noise_sigma_n * unit_noise(rng_);
    if (drive.stuck) reported = drive.stuck_n;
    drive.set_force(reported);
    drive.set_effort(forces_n_[i]);
    drive.load_n = forces_n_[i];
    if (force_) force_->set_force(static_cast<int>(i), reported);
  }
}

void SimDevice::set_clock(double now_s) noexcept {
  now_s_ = now_s;
  for (SimNode* node : simulated_)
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
  for (std::size_t i = 0; i < drives_.size(); ++i) {
    if (!present_[i]) continue;
    drives_[i]->advance_to(now_s, sent);
    moved = drives_[i]->free_run(now_s) || moved;
  }
  if (present_[3]) io_->advance_to(now_s, sent);
  if (force_) force_->advance_to(now_s, sent);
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
  const auto leg = static_cast<std::size_t>(std::clamp<int>(f.node, 1, 3) - 1);
  if (takes_node(f.kind) && !present_[leg]) {
    if (sink_)
      sink_({now_s_, drives_[leg]->id(),
             std::string(to_string(f.kind)) + " not applied: the node is not simulated"});
    return;
  }
  SimDrive& drive = *drives_[leg];
  switch (f.kind) {
    case FaultKind::drive_fault:
      drive.fault(out, 0x2310);
      break;  // continuous over-current
    case FaultKind::heartbeat_loss:
      drive.silent = true;
      break;
    case FaultKind::node_reboot:
      drive.reboot(out);
      draw_encoder_offset(leg);  // an incremental encoder forgets where it was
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
    case FaultKind::strap_close:
      io_->strap_closed = f.kind == FaultKind::strap_close;
      break;
    case FaultKind::switch_broken:
      set_switches_work(static_cast<int>(leg), false);
      break;
    case FaultKind::obstacle:
      set_obstacle(static_cast<int>(leg), kObstacleForceN);
      break;
    case FaultKind::wrong_setpoint:
      drive.wrong_setpoint_since_s = now_s_;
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
