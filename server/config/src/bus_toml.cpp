// [[bus.node]] tables to canopen::BusDescription (bus_toml.hpp). Millimetres in the file, SI in
// the description; every key a node's role does not have is refused.
#include "bus_toml.hpp"

#include <array>
#include <cmath>
#include <map>
#include <optional>

namespace ankle::config {
namespace {

using canopen::NodeRole;

constexpr std::array<NodeRole, 5> kRoles = {NodeRole::leg1, NodeRole::leg2, NodeRole::leg3,
                                            NodeRole::strap_io, NodeRole::force};

std::optional<NodeRole> role_named(const std::string& name) {
  for (const NodeRole role : kRoles)
    if (canopen::to_string(role) == name) return role;
  return std::nullopt;
}

class NodeReader {
 public:
  NodeReader(const Reader& r, std::size_t index)
      : r_(r), prefix_("bus.node[" + std::to_string(index) + "].") {}

  [[nodiscard]] std::string key(const std::string& k) const { return prefix_ + k; }
  [[nodiscard]] const toml::node* node(const std::string& k) const { return r_.node(key(k)); }
  [[noreturn]] void fail(const std::string& k, const std::string& why) const {
    const toml::node* at = node(k);
    r_.fail(at != nullptr ? at : r_.node(prefix_.substr(0, prefix_.size() - 1)), key(k), why);
  }
  void only(const std::string& table, const std::set<std::string>& allowed) const {
    r_.only(table.empty() ? prefix_.substr(0, prefix_.size() - 1) : key(table), allowed);
  }

  /// A whole number within [lo, hi] (hexadecimal in the file where it is an object or an id).
  template <typename T>
  bool integer(const std::string& k, T& out, double lo, double hi) const {
    double v = 0.0;
    if (!r_.bounded(key(k), v, lo, hi)) return false;
    if (v != std::floor(v)) fail(k, "expected a whole number");
    out = static_cast<T>(v);
    return true;
  }
  /// A length or speed in millimetres, stored in metres.
  bool millimetres(const std::string& k, double& out_m) const {
    double mm = out_m * 1e3;
    if (!r_.number(key(k), mm)) return false;
    out_m = mm * 1e-3;
    return true;
  }
  bool number(const std::string& k, double& out) const { return r_.number(key(k), out); }
  bool string(const std::string& k, std::string& out) const { return r_.string(key(k), out); }
  bool boolean(const std::string& k, bool& out) const { return r_.boolean(key(k), out); }

 private:
  const Reader& r_;
  std::string prefix_;
};

void read_identity(const NodeReader& n, canopen::ExpectedIdentity& id) {
  n.only("identity", {"vendor_id", "product_code", "revision_min", "revision_max"});
  std::uint32_t v = 0;
  if (n.integer("identity.vendor_id", v, 0, 0xFFFFFFFF)) id.vendor_id = v;
  if (n.integer("identity.product_code", v, 0, 0xFFFFFFFF)) id.product_code = v;
  n.integer("identity.revision_min", id.revision_min, 0, 0xFFFFFFFF);
  n.integer("identity.revision_max", id.revision_max, 0, 0xFFFFFFFF);
}

/// A PDO-mapped value's type, "i16" or "i32".
void read_wire_type(const NodeReader& n, const std::string& k, canopen::WireType& out) {
  std::string type = "i16";
  if (!n.string(k, type)) return;
  if (type != "i16" && type != "i32") n.fail(k, "expected \"i16\" or \"i32\"");
  out = type == "i16" ? canopen::WireType::i16 : canopen::WireType::i32;
}

void read_drive(const NodeReader& n, canopen::DriveDescription& d) {
  n.only("", {"role", "node_id", "eds", "dcf", "identity", "encoder", "units", "force", "effort",
              "homing", "pdo"});
  n.string("eds", d.eds_file);
  n.string("dcf", d.dcf_file);
  read_identity(n, d.identity);
  std::string encoder = "absolute";
  if (n.string("encoder", encoder)) {
    if (encoder != "absolute" && encoder != "incremental")
      n.fail("encoder", "expected \"absolute\" or \"incremental\"");
    d.absolute_encoder = encoder == "absolute";
  }
  n.only("units", {"increments_per_mm", "velocity_increments_per_mm_s", "inverted"});
  double per_mm = d.units.increments_per_m * 1e-3;
  if (n.number("units.increments_per_mm", per_mm)) d.units.increments_per_m = per_mm * 1e3;
  per_mm = d.units.velocity_increments_per_m_s * 1e-3;
  if (n.number("units.velocity_increments_per_mm_s", per_mm))
    d.units.velocity_increments_per_m_s = per_mm * 1e3;
  n.boolean("units.inverted", d.units.inverted);
  n.only("force", {"node_id", "tpdo", "index", "subindex", "type", "newton_per_unit"});
  canopen::ForceInput& f = d.force;
  n.integer("force.node_id", f.node, 1, 127);
  n.integer("force.tpdo", f.tpdo, 0, 255);
  n.integer("force.index", f.object.index, 0x1000, 0xFFFF);
  n.integer("force.subindex", f.object.subindex, 0, 255);
  read_wire_type(n, "force.type", f.type);
  n.number("force.newton_per_unit", f.newton_per_unit);
  if (n.node("effort") != nullptr) {  // none: the drive's EDS has no effort (docs/can.md)
    n.only("effort", {"index", "subindex", "type", "newton_per_unit"});
    canopen::EffortInput& e = d.effort.emplace();
    n.integer("effort.index", e.object.index, 0x1000, 0xFFFF);
    n.integer("effort.subindex", e.object.subindex, 0, 255);
    read_wire_type(n, "effort.type", e.type);
    n.number("effort.newton_per_unit", e.newton_per_unit);
  }
  n.only("homing", {"method", "switch_speed_mm_s", "zero_speed_mm_s", "acceleration_mm_s2",
                    "offset_mm", "timeout_s"});
  canopen::HomingDescription& h = d.homing;
  n.integer("homing.method", h.method, -128, 127);
  n.millimetres("homing.switch_speed_mm_s", h.switch_speed_m_s);
  n.millimetres("homing.zero_speed_mm_s", h.zero_speed_m_s);
  n.millimetres("homing.acceleration_mm_s2", h.acceleration_m_s2);
  n.millimetres("homing.offset_mm", h.offset_m);
  n.number("homing.timeout_s", h.timeout_s);
  n.only("pdo", {"rpdo", "tpdo_position", "tpdo_velocity"});
  n.integer("pdo.rpdo", d.rpdo, 0, 255);
  n.integer("pdo.tpdo_position", d.tpdo_position, 0, 255);
  n.integer("pdo.tpdo_velocity", d.tpdo_velocity, 0, 255);
}

}  // namespace

canopen::BusDescription read_bus(const Reader& r) {
  r.only("bus", {"node"});
  const toml::node* nodes = r.node("bus.node");
  if (nodes == nullptr) return canopen::BusDescription::simulated();
  const toml::array* list = nodes->as_array();
  if (list == nullptr || !list->is_array_of_tables())
    r.fail(nodes, "bus.node", "expected [[bus.node]] tables");
  canopen::BusDescription d;
  std::map<NodeRole, std::size_t> index_of;  // which table describes a role
  for (std::size_t i = 0; i < list->size(); ++i) {
    const NodeReader n(r, i);
    std::string name;
    if (!n.string("role", name))
      n.fail("role", "every node needs its role (leg1, leg2, leg3, strap_io, force)");
    const std::optional<NodeRole> role = role_named(name);
    if (!role) n.fail("role", "\"" + name + "\" is none of leg1, leg2, leg3, strap_io, force");
    if (index_of.count(*role) != 0)
      n.fail("role", "\"" + name + "\" is described twice (also bus.node[" +
                         std::to_string(index_of[*role]) + "])");
    index_of[*role] = i;
    std::uint8_t id = 0;
    if (!n.integer("node_id", id, 1, 127)) n.fail("node_id", "every node needs its node id");
    switch (*role) {
      case NodeRole::leg1:
      case NodeRole::leg2:
      case NodeRole::leg3: {
        canopen::DriveDescription& drive = d.legs[static_cast<std::size_t>(*role)];
        drive = {};
        drive.node = id;
        read_drive(n, drive);
        break;
      }
      case NodeRole::strap_io:
        n.only("", {"role", "node_id", "eds", "dcf", "identity", "pdo"});
        d.strap_io = {};
        d.strap_io.node = id;
        n.string("eds", d.strap_io.eds_file);
        n.string("dcf", d.strap_io.dcf_file);
        read_identity(n, d.strap_io.identity);
        n.only("pdo", {"rpdo", "tpdo"});
        n.integer("pdo.rpdo", d.strap_io.rpdo, 0, 255);
        n.integer("pdo.tpdo", d.strap_io.tpdo, 0, 255);
        break;
      case NodeRole::force: {
        n.only("", {"role", "node_id", "eds", "dcf", "identity", "device_profile"});
        canopen::ForceNodeDescription& f = d.force_node.emplace();
        f.node = id;
        n.string("eds", f.eds_file);
        n.string("dcf", f.dcf_file);
        read_identity(n, f.identity);
        n.integer("device_profile", f.device_profile, 0, 0xFFFF);
        break;
      }
    }
  }
  // A description missing a leg or the strap would run with the default's node there: a
  // description is given whole or not at all.
  for (const NodeRole role : {NodeRole::leg1, NodeRole::leg2, NodeRole::leg3, NodeRole::strap_io})
    if (index_of.count(role) == 0)
      r.fail(nodes, "bus.node",
             "no node has role \"" + std::string(canopen::to_string(role)) +
                 "\": a bus description names every leg and the strap I/O node");
  try {
    canopen::validate(d);
  } catch (const canopen::BusDescriptionError& e) {
    NodeReader(r, index_of.at(e.role())).fail(e.key(), e.why());
  }
  return d;
}

std::string default_bus_toml() {
  std::string text = R"(
# The bus (docs/can.md, "Bringing up a drive from its EDS"): one [[bus.node]] per node, every
# leg and the strap I/O node (a description is given whole); this is the simulated device.
# role: leg1..leg3 (CiA 402 drive), strap_io (CiA 401), force (a separate measuring node, CiA 404)
# identity: what 0x1018 must report (a mismatch refuses the node at boot; leave out what is not
#   to be checked). units: increments per mm and per mm/s; inverted = true when a positive
#   increment shortens the leg. encoder: "absolute" or "incremental" (homing 35/37 needs the
#   former). force: the leg's force object (index, subindex, type i16/i32, newton_per_unit) in
#   TPDO number tpdo of this drive, or of the node node_id (role force). effort: the drive's own
#   torque actual (0x6077, ‰) and the leg force a unit is, mapped after the velocity; leave it
#   out for a drive that has none (then active programs are refused). homing: CiA 402 method
#   (35/37 current position, 17/18 limit switch, 1/2 limit switch and index pulse). pdo: numbers.
)";
  for (int leg = 1; leg <= 3; ++leg) {
    const std::string n = std::to_string(leg);
    text += "\n[[bus.node]]\nrole = \"leg";
    text += n;
    text += "\"\nnode_id = ";
    text += n;
    text += "\neds = \"ankle-sim-drive.eds\"\ndcf = \"ankle-sim-node-";
    text += n;
    text += R"(.dcf"
encoder = "absolute"
identity = { vendor_id = 0x00A4C1E0, product_code = 0x00000192, revision_min = 0x00010000, revision_max = 0x0001FFFF }
units = { increments_per_mm = 1000.0, velocity_increments_per_mm_s = 1000.0, inverted = false }
force = { tpdo = 2, index = 0x2100, subindex = 0, type = "i16", newton_per_unit = 0.1 }
effort = { index = 0x6077, subindex = 0, type = "i16", newton_per_unit = 1.0 }
homing = { method = 37, switch_speed_mm_s = 5.0, zero_speed_mm_s = 1.0, acceleration_mm_s2 = 50.0, offset_mm = 0.0, timeout_s = 30.0 }
pdo = { rpdo = 1, tpdo_position = 1, tpdo_velocity = 2 }
)";
  }
  text += R"(
[[bus.node]]
role = "strap_io"
node_id = 10
eds = "ankle-sim-io.eds"
dcf = "ankle-sim-node-10.dcf"
identity = { vendor_id = 0x00A4C1E0, product_code = 0x00000191, revision_min = 0x00010000, revision_max = 0x0001FFFF }
pdo = { rpdo = 1, tpdo = 1 }
)";
  return text;
}

}  // namespace ankle::config
