#include "device_report.hpp"

#include <cmath>
#include <string>

#include "ankle/core/units.hpp"
#include "ankle/device/log.hpp"

namespace ankle::daemon {

void log_safety_event(const canopen::Master& master, const safety::SafetyEvent& e,
                      const store::SafetyEventRecord& record) {
  // In the API's units, as the log writes numbers; a NaN (the API's null) and no single leg
  // are left empty.
  const auto number = [](std::string_view key, double v) {
    return std::isfinite(v) ? log::Field(key, v) : log::Field(key, "");
  };
  // The node a CANopen event is about: its frame's, else its leg's drive.
  int node = 0;
  if (e.cob_id != 0)
    node = e.cob_id & 0x7F;
  else if (e.leg >= 0)
    node = master.node_of(e.leg);
  log::warn("safety",
            {{"kind", std::string(safety::to_string(e.kind))},
             {"action", std::string(safety::to_string(e.action))},
             {"leg", record.leg ? std::to_string(*record.leg) : std::string()},
             {"node", node},
             number("value", record.value),
             number("limit", record.limit),
             {"unit", record.unit},
             {"cob_id", e.cob_id != 0 ? canopen::hex32(e.cob_id) : std::string()},
             // What the check read at the trip, to explain it (docs/safety.md).
             number("cycle_ms", e.inputs.cycle_s * 1e3),
             number("measured_deg_s", core::rad_to_deg(e.inputs.measured_rate_rad_s)),
             number("commanded_deg_s", core::rad_to_deg(e.inputs.commanded_rate_rad_s)),
             number("measured_accel_deg_s2", core::rad_to_deg(e.inputs.measured_accel_rad_s2)),
             number("expected_accel_deg_s2", core::rad_to_deg(e.inputs.expected_accel_rad_s2)),
             number("force_n", e.inputs.force_n)});
}

}  // namespace ankle::daemon
