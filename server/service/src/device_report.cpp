#include "device_report.hpp"

#include <string>

#include "ankle/device/log.hpp"

namespace ankle::daemon {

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
