#include "device_report.hpp"

#include <string>

#include "ankle/daemon/log.hpp"

namespace ankle::daemon {

nlohmann::json node_identities(const canopen::Master& master) {
  nlohmann::json nodes = nlohmann::json::array();
  for (int slot = 0; slot <= canopen::kDriveCount; ++slot) {
    const canopen::NodeIdentity& id = master.identity(slot);
    nodes.push_back({{"node", id.node},
                     {"role", slot < canopen::kDriveCount ? "drive" : "io"},
                     {"device_type", canopen::hex32(id.device_type)},
                     {"vendor_id", canopen::hex32(id.vendor_id)},
                     {"product_code", canopen::hex32(id.product_code)},
                     {"revision", canopen::hex32(id.revision)},
                     {"serial_number", canopen::hex32(id.serial_number)},
                     {"name", id.device_name},
                     {"hardware_version", id.hardware_version},
                     {"software_version", id.software_version}});
  }
  return nodes;
}

nlohmann::json refusal_json(const BootRefusal& r) {
  const auto text_or_null = [](const std::string& t) {
    return t.empty() ? nlohmann::json() : nlohmann::json(t);
  };
  return {{"node", r.node},
          {"step", r.step},
          {"object", text_or_null(r.object)},
          {"abort_code", text_or_null(abort_code_text(r.abort_code))},
          {"why", r.reason},
          {"protects", text_or_null(r.protects)},
          {"message", r.message}};
}

nlohmann::json refused_device_json(const BootRefusal& refusal, bool simulated) {
  const nlohmann::json unknown = {nullptr, nullptr, nullptr};
  nlohmann::json drives = nlohmann::json::array();
  for (int node = 1; node <= canopen::kDriveCount; ++node)
    drives.push_back({{"node", node}, {"state", "unknown"}, {"nmt", "unknown"}});
  return {{"state", "refused"},
          {"mode", simulated ? "simulated" : "hardware"},
          {"pose_deg", unknown},
          {"displacement_mm", unknown},
          {"force_n", unknown},
          {"strap_closed", false},
          {"buckle_powered", false},
          {"stop_pressed", false},
          {"drives", std::move(drives)},
          {"io_nmt", "unknown"},
          {"nodes", nlohmann::json::array()},
          {"faults", nlohmann::json::array()},
          {"latched", false},
          {"t_s", 0.0},
          {"session_id", nullptr},
          {"io_known", false},
          {"live", false},
          {"session", nullptr},
          {"refusal", refusal_json(refusal)}};
}

void log_safety_event(const canopen::Master& master, const safety::SafetyEvent& e,
                      const nlohmann::json& notification) {
  const auto text = [&notification](const char* key) {
    const nlohmann::json& v = notification.contains(key) ? notification[key] : nlohmann::json();
    return v.is_null() ? std::string() : v.is_string() ? v.get<std::string>() : v.dump();
  };
  // The node a CANopen event is about: its frame's, else its leg's drive.
  int node = 0;
  if (e.cob_id != 0)
    node = e.cob_id & 0x7F;
  else if (e.leg >= 0)
    node = master.node_of(e.leg);
  log::warn("safety", {{"kind", std::string(safety::to_string(e.kind))},
                       {"action", std::string(safety::to_string(e.action))},
                       {"leg", text("leg")},
                       {"node", node},
                       {"value", text("value")},
                       {"limit", text("limit")},
                       {"unit", text("unit")},
                       {"cob_id", e.cob_id != 0 ? canopen::hex32(e.cob_id) : std::string()}});
}

}  // namespace ankle::daemon
