// The bus description's default (the simulated device), its validation and the PDO plan made
// from it (bus_description.hpp, pdo_set.hpp). Configuration code: throws BusDescriptionError
// naming the node and the key.
#include "ankle/canopen/bus_description.hpp"

#include <cmath>
#include <limits>
#include <set>

#include "ankle/canopen/cia401.hpp"
#include "ankle/canopen/cia402.hpp"
#include "ankle/canopen/master.hpp"
#include "ankle/canopen/services.hpp"
#include "pdo_set.hpp"

namespace ankle::canopen {
namespace {

constexpr std::uint32_t kSimVendor = 0x00A4C1E0;
constexpr std::uint32_t kSimRevisionMin = 0x00010000, kSimRevisionMax = 0x0001FFFF;
constexpr std::uint8_t kMasterNode = 0x7F;

NodeRole leg_role(int leg) {
  return static_cast<NodeRole>(leg);
}

bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

bool pdo_number(std::uint8_t n) {
  return n >= 1 && n <= pdo::kRecordsPerKind;
}

/// The objects the master maps itself: a force cannot be one of them.
bool master_object(ObjectAddress a) {
  for (const std::uint16_t index :
       {kIndexControlword, kIndexStatusword, kIndexTargetPosition, kIndexPositionActual,
        kIndexVelocityActual, kIndexDigitalInputs, kIndexDigitalOutputs})
    if (a.index == index) return true;
  return false;
}

void validate_identity(NodeRole role, const ExpectedIdentity& id) {
  if (id.revision_min > id.revision_max)
    throw BusDescriptionError(role, "identity.revision_min",
                              "revision_min " + hex32(id.revision_min) + " is above revision_max " +
                                  hex32(id.revision_max));
}

void validate_drive(NodeRole role, const DriveDescription& d) {
  const DriveUnits& u = d.units;
  // One metre of travel must fit the drive's 32-bit position.
  constexpr double max_per_m = std::numeric_limits<std::int32_t>::max();
  if (!positive(u.increments_per_m) || u.increments_per_m > max_per_m)
    throw BusDescriptionError(role, "units.increments_per_mm",
                              "must be positive, finite and fit a 32-bit position over 1 m");
  if (!positive(u.velocity_increments_per_m_s) || u.velocity_increments_per_m_s > max_per_m)
    throw BusDescriptionError(role, "units.velocity_increments_per_mm_s",
                              "must be positive, finite and fit a 32-bit velocity up to 1 m/s");
  if (!pdo_number(d.rpdo)) throw BusDescriptionError(role, "pdo.rpdo", "must be 1..4");
  if (!pdo_number(d.tpdo_position))
    throw BusDescriptionError(role, "pdo.tpdo_position", "must be 1..4");
  if (!pdo_number(d.tpdo_velocity))
    throw BusDescriptionError(role, "pdo.tpdo_velocity", "must be 1..4");
  const ForceInput& f = d.force;
  if (!pdo_number(f.tpdo)) throw BusDescriptionError(role, "force.tpdo", "must be 1..4");
  if (master_object(f.object))
    throw BusDescriptionError(role, "force.index",
                              to_string(f.object) +
                                  " is an object the master maps itself (controlword, statusword, "
                                  "target, position, velocity, the I/O node's bits)");
  if (!std::isfinite(f.newton_per_unit) || f.newton_per_unit == 0.0)
    throw BusDescriptionError(role, "force.newton_per_unit", "must be finite and not 0");
  if (d.effort) {
    if (master_object(d.effort->object) || d.effort->object == f.object)
      throw BusDescriptionError(
          role, "effort.index",
          to_string(d.effort->object) + " is an object the master maps for something else");
    if (!std::isfinite(d.effort->newton_per_unit) || d.effort->newton_per_unit == 0.0)
      throw BusDescriptionError(role, "effort.newton_per_unit", "must be finite and not 0");
  }
  const HomingDescription& h = d.homing;
  switch (h.method) {
    case 35:
    case 37:
      if (!d.absolute_encoder)
        throw BusDescriptionError(
            role, "homing.method",
            "method " + std::to_string(h.method) +
                " homes on the current position, which only an absolute "
                "encoder knows (encoder = \"incremental\"): use 17/18 or 1/2");
      break;
    case 1:
    case 2:
    case 17:
    case 18:
      break;
    default:
      throw BusDescriptionError(role, "homing.method",
                                "method " + std::to_string(h.method) +
                                    " is not one the master runs (35, 37, 17, 18, 1, 2)");
  }
  if (!positive(h.switch_speed_m_s))
    throw BusDescriptionError(role, "homing.switch_speed_mm_s", "must be positive");
  if (!positive(h.zero_speed_m_s))
    throw BusDescriptionError(role, "homing.zero_speed_mm_s", "must be positive");
  if (!positive(h.acceleration_m_s2))
    throw BusDescriptionError(role, "homing.acceleration_mm_s2", "must be positive");
  if (!std::isfinite(h.offset_m))
    throw BusDescriptionError(role, "homing.offset_mm", "must be finite");
  if (!positive(h.timeout_s))
    throw BusDescriptionError(role, "homing.timeout_s", "must be positive");
  validate_identity(role, d.identity);
}

/// Maps one more object into `spec`; one that no longer fits a CAN frame names the key that put
/// it there.
void add(pdo::Spec& spec, std::uint32_t entry, pdo::Field field, int leg, bool is_signed,
         NodeRole role, const char* key) {
  unsigned bits = entry & 0xFF;
  for (std::size_t i = 0; i < spec.count; ++i)
    bits += spec.mapped[i].bits();
  if (spec.count == pdo::kMaxEntries || bits > 64)
    throw BusDescriptionError(role, key,
                              std::string(spec.transmit() ? "TPDO" : "RPDO") +
                                  std::to_string(spec.number()) + " would carry " +
                                  std::to_string(bits) +
                                  " bits; a CAN frame has 64 (give its objects other PDOs)");
  spec.mapped[spec.count++] = {entry, field, static_cast<std::uint8_t>(leg), is_signed};
}

/// The spec of PDO `number` of a node plan, added when it is not there yet.
pdo::Spec& spec_of(pdo::NodePlan& n, bool transmit, std::uint8_t number) {
  const auto comm =
      static_cast<std::uint16_t>((transmit ? pdo::kTpdoComm : pdo::kRpdoComm) + number - 1);
  for (std::size_t i = 0; i < n.pdo_count; ++i)
    if (n.pdos[i].comm_index == comm) return n.pdos[i];
  pdo::Spec& s = n.pdos[n.pdo_count++];
  s.comm_index = comm;
  // CiA 301's predefined connection set: RPDO n at 0x100 + 0x100·n, TPDO n at 0x080 + 0x100·n.
  s.cob_id = (transmit ? 0x080U : 0x100U) + 0x100U * number + n.node;
  return s;
}

}  // namespace

std::string_view to_string(NodeRole role) noexcept {
  switch (role) {
    case NodeRole::leg1:
      return "leg1";
    case NodeRole::leg2:
      return "leg2";
    case NodeRole::leg3:
      return "leg3";
    case NodeRole::strap_io:
      return "strap_io";
    case NodeRole::force:
      return "force";
  }
  return "unknown";
}

BusDescriptionError::BusDescriptionError(NodeRole role, std::string key, const std::string& why)
    : std::invalid_argument(std::string(to_string(role)) + ": " + key + ": " + why),
      role_(role),
      key_(std::move(key)),
      why_(why) {}

BusDescription BusDescription::simulated() {
  BusDescription d;
  for (int leg = 0; leg < kLegCount; ++leg) {
    DriveDescription& drive = d.legs[static_cast<std::size_t>(leg)];
    drive.node = static_cast<std::uint8_t>(leg + 1);
    drive.eds_file = "ankle-sim-drive.eds";
    drive.dcf_file = "ankle-sim-node-" + std::to_string(leg + 1) + ".dcf";
    drive.identity = {kSimVendor, 0x192, kSimRevisionMin, kSimRevisionMax};
    drive.effort = EffortInput{};
  }
  d.strap_io.node = 10;
  d.strap_io.eds_file = "ankle-sim-io.eds";
  d.strap_io.dcf_file = "ankle-sim-node-10.dcf";
  d.strap_io.identity = {kSimVendor, 0x191, kSimRevisionMin, kSimRevisionMax};
  return d;
}

std::string legs_without_effort(const BusDescription& d) {
  std::string legs;
  for (int leg = 0; leg < kLegCount; ++leg)
    if (!d.legs[static_cast<std::size_t>(leg)].effort)
      legs += (legs.empty() ? "" : ",") + std::string(to_string(leg_role(leg)));
  return legs;
}

void validate(const BusDescription& d) {
  std::set<std::uint8_t> ids;
  const auto unique_id = [&ids](NodeRole role, std::uint8_t node) {
    if (node < 1 || node > 127)
      throw BusDescriptionError(role, "node_id", "must be 1..127, got " + std::to_string(node));
    if (node == kMasterNode)
      throw BusDescriptionError(role, "node_id", "127 (0x7F) is the master's own node id");
    if (!ids.insert(node).second)
      throw BusDescriptionError(role, "node_id",
                                "node " + std::to_string(node) + " is already another role's");
  };
  for (int leg = 0; leg < kLegCount; ++leg)
    unique_id(leg_role(leg), d.legs[static_cast<std::size_t>(leg)].node);
  unique_id(NodeRole::strap_io, d.strap_io.node);
  if (d.force_node) unique_id(NodeRole::force, d.force_node->node);
  bool force_node_used = false;
  for (int leg = 0; leg < kLegCount; ++leg) {
    const DriveDescription& drive = d.legs[static_cast<std::size_t>(leg)];
    validate_drive(leg_role(leg), drive);
    const std::uint8_t from = drive.force.node;
    if (from == 0 || from == drive.node) continue;
    if (!d.force_node || d.force_node->node != from)
      throw BusDescriptionError(leg_role(leg), "force.node_id",
                                "node " + std::to_string(from) +
                                    " is neither this leg's drive nor the description's force "
                                    "node");
    force_node_used = true;
  }
  if (!pdo_number(d.strap_io.rpdo))
    throw BusDescriptionError(NodeRole::strap_io, "pdo.rpdo", "must be 1..4");
  if (!pdo_number(d.strap_io.tpdo))
    throw BusDescriptionError(NodeRole::strap_io, "pdo.tpdo", "must be 1..4");
  validate_identity(NodeRole::strap_io, d.strap_io.identity);
  if (d.force_node) {
    validate_identity(NodeRole::force, d.force_node->identity);
    if (!force_node_used)
      throw BusDescriptionError(NodeRole::force, "role",
                                "no leg takes its force from this node (force.node_id)");
  }
  (void)pdo::make_plan(d);  // every PDO within 8 bytes
}

namespace pdo {

Plan make_plan(const BusDescription& d) {
  Plan plan;
  // Drives first (slots 0..2), so a drive's plan is found by its leg.
  for (int leg = 0; leg < kLegCount; ++leg) {
    const DriveDescription& drive = d.legs[static_cast<std::size_t>(leg)];
    NodePlan& n = plan.nodes[plan.node_count++];
    n.node = drive.node;
    n.kind = NodeKind::drive;
    n.slot = leg;
    n.identity = drive.identity;
    n.device_profile = 0x0192;
    const NodeRole role = leg_role(leg);
    Spec& rx = spec_of(n, false, drive.rpdo);
    add(rx, entry(kIndexControlword, 0, 16), Field::controlword, leg, false, role, "pdo.rpdo");
    add(rx, entry(kIndexTargetPosition, 0, 32), Field::target, leg, true, role, "pdo.rpdo");
    Spec& position = spec_of(n, true, drive.tpdo_position);
    add(position, entry(kIndexStatusword, 0, 16), Field::statusword, leg, false, role,
        "pdo.tpdo_position");
    add(position, entry(kIndexPositionActual, 0, 32), Field::position, leg, true, role,
        "pdo.tpdo_position");
  }
  {
    NodePlan& n = plan.nodes[plan.node_count++];
    n.node = d.strap_io.node;
    n.kind = NodeKind::io;
    n.slot = kLegCount;
    n.identity = d.strap_io.identity;
    n.device_profile = 0x0191;
    add(spec_of(n, false, d.strap_io.rpdo), entry(kIndexDigitalOutputs, 1, 8), Field::outputs, 0,
        false, NodeRole::strap_io, "pdo.rpdo");
    add(spec_of(n, true, d.strap_io.tpdo), entry(kIndexDigitalInputs, 1, 8), Field::inputs, 0,
        false, NodeRole::strap_io, "pdo.tpdo");
  }
  NodePlan* force_node = nullptr;
  if (d.force_node) {
    force_node = &plan.nodes[plan.node_count++];
    force_node->node = d.force_node->node;
    force_node->kind = NodeKind::force;
    force_node->slot = kLegCount + 1;
    force_node->identity = d.force_node->identity;
    force_node->device_profile = d.force_node->device_profile;
  }
  // The force, then the velocity and the effort: the simulated drive's TPDO2.
  for (int leg = 0; leg < kLegCount; ++leg) {
    const DriveDescription& drive = d.legs[static_cast<std::size_t>(leg)];
    const ForceInput& f = drive.force;
    const bool own = f.node == 0 || f.node == drive.node;
    NodePlan& n = own ? plan.nodes[static_cast<std::size_t>(leg)] : *force_node;
    add(spec_of(n, true, f.tpdo), entry(f.object.index, f.object.subindex, bits_of(f.type)),
        Field::force, leg, true, leg_role(leg), "force.tpdo");
  }
  for (int leg = 0; leg < kLegCount; ++leg) {
    const DriveDescription& drive = d.legs[static_cast<std::size_t>(leg)];
    add(spec_of(plan.nodes[static_cast<std::size_t>(leg)], true, drive.tpdo_velocity),
        entry(kIndexVelocityActual, 0, 32), Field::velocity, leg, true, leg_role(leg),
        "pdo.tpdo_velocity");
    if (drive.effort)
      add(spec_of(plan.nodes[static_cast<std::size_t>(leg)], true, drive.tpdo_velocity),
          entry(drive.effort->object.index, drive.effort->object.subindex,
                bits_of(drive.effort->type)),
          Field::effort, leg, true, leg_role(leg), "effort");
  }
  return plan;
}

}  // namespace pdo
}  // namespace ankle::canopen
