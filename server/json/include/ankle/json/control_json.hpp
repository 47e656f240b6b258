// The control loop's results in the JSON of the public API (degrees, millimetres, newtons):
// safety events, repetition reports, loop statistics. Shared by `ankled run`, REST and the
// WebSocket.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/control/control_loop.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/recording/session_recorder.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::json {

/// {"t_s","kind","value","limit","unit","action","leg"}: value and limit in the API's units
/// (N, N/s, mm, deg, deg/s, deg/s², s, or the node id), leg 1..3 or null.
nlohmann::json safety_event(const safety::SafetyEvent& e);
nlohmann::json repetition(const session::RepetitionReport& r);
nlohmann::json loop_stats(const control::LoopStats& s);

/// Radians to degrees and metres to millimetres, per element.
nlohmann::json degrees(const std::array<double, 3>& rad);
nlohmann::json millimetres(const std::array<double, 3>& m);

/// The names of the hazards set in a latched mask.
nlohmann::json hazard_names(std::uint32_t mask);

/// A telemetry sample as the WebSocket "telemetry" notification and DDS Telemetry carry it:
/// degrees, millimetres, newtons; `sample_unix_s` is the sample's time on the wall clock.
nlohmann::json telemetry(const control::TelemetrySample& s, double sample_unix_s);

/// Who started a session and when: carried by its repetition and summary notifications, so
/// that what a hospital logs from them stands on its own (DDS RepetitionReport, SessionSummary).
struct SessionContext {
  std::int64_t id = 0;
  std::string patient_pseudonym;
  std::string started_by;       ///< the user name of the therapist who started it
  double started_unix_s = 0.0;  ///< when it started moving, on the wall clock
};

/// A repetition report as REST, the WebSocket and DDS carry it: repetition() and the wall-clock
/// time it ended.
nlohmann::json repetition(const session::RepetitionReport& r, double ended_unix_s);

/// The "session" notifications (WebSocket and DDS): a state change, a finished repetition
/// (with the session's context and plan), and the summary when the session ends. The patient
/// appears only by pseudonym.
nlohmann::json session_state_event(std::int64_t session_id, const std::string& patient_pseudonym,
                                   control::SessionState state, int cycle, int cycles,
                                   double elapsed_s);
nlohmann::json repetition_event(const SessionContext& session, const core::PlanSpec& plan,
                                const nlohmann::json& repetition);
nlohmann::json summary_event(const SessionContext& session, const nlohmann::json& summary);

/// What a finished session achieved, over its repetitions (DDS SessionSummary, docs/dds.md):
/// {"outcome","profile","motion","amplitude_deg","amplitude_neg_deg","omega_max_deg_s",
///  "cycles_planned","repetitions","duration_s","rom_positive_deg","rom_negative_deg",
///  "peak_force_n","mean_constant_speed_fraction","mean_sparc","fluctuations",
///  "max_tracking_error_mm","safety_events","started_unix_s","ended_unix_s","started_by",
///  "ramp_s","hold_s","warmup_cycles","planned_duration_s"}. Means are over the repetitions
/// after warm-up (all of them when every one was warm-up); the largest values over all.
nlohmann::json session_summary(std::string_view outcome, const core::Plan& plan,
                               const std::vector<session::RepetitionReport>& repetitions,
                               double duration_s, int safety_events, const SessionContext& session,
                               double ended_unix_s);

}  // namespace ankle::json
