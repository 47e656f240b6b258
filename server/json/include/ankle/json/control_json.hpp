// The control loop's results in the JSON of the public API (degrees, millimetres, newtons):
// safety events, repetition reports, loop statistics. Shared by `ankled run`, REST and the
// WebSocket.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/control/control_loop.hpp"
#include "ankle/control/session_recorder.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::json {

/// {"t_s","kind","value","limit","unit","action","leg"}: value and limit in the API's units
/// (N, N/s, mm, deg, deg/s, deg/s², s, or the node id), leg 1..3 or null.
nlohmann::json safety_event(const safety::SafetyEvent& e);
nlohmann::json repetition(const control::RepetitionReport& r);
nlohmann::json loop_stats(const control::LoopStats& s);

}  // namespace ankle::json
