// One log line per safety event, so that the journal names the hazard, the leg or node and the
// values as the API does.
#pragma once

#include "ankle/canopen/master.hpp"
#include "ankle/safety/supervisor.hpp"
#include "ankle/store/records.hpp"

namespace ankle::daemon {

/// `event=safety kind=… action=… leg=… node=… value=… limit=… unit=… cob_id=…`; the values
/// as the event's API notification gives them (`record`: mm, deg, N).
void log_safety_event(const canopen::Master& master, const safety::SafetyEvent& event,
                      const store::SafetyEventRecord& record);

}  // namespace ankle::daemon
