// What a finished therapy session achieved, over its repetitions (docs/dds.md SessionSummary,
// the WebSocket's "summary" event): computed once, here, from the recorder's reports; the
// edges only name its fields. No JSON.
#pragma once

#include <optional>
#include <vector>

#include "ankle/control/loop_types.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/recording/session_recorder.hpp"

namespace ankle::session {

struct SessionSummary {
  control::SessionState outcome = control::SessionState::completed;  ///< terminal
  core::PlanSpec plan;                                               ///< as the therapist set it
  double planned_duration_s = 0.0;                                   ///< the plan's own duration
  int repetitions = 0;                                               ///< finished, warm-up included
  double duration_s = 0.0;                                           ///< from the start to the end
  double rom_positive_deg = 0.0;  ///< the largest over the session
  double rom_negative_deg = 0.0;
  double peak_force_n = 0.0;
  /// Means over the repetitions after warm-up (over all of them when every one was warm-up);
  /// none when there is nothing to average.
  std::optional<double> mean_constant_speed_fraction, mean_sparc;
  int fluctuations = 0;  ///< summed over repetitions
  double max_tracking_error_mm = 0.0;
  int safety_events = 0;
};

/// The summary of a session of `plan` that ended in `outcome` after `duration_s`.
[[nodiscard]] SessionSummary summarize(control::SessionState outcome, const core::Plan& plan,
                                       const std::vector<RepetitionReport>& repetitions,
                                       double duration_s, int safety_events);

}  // namespace ankle::session
