// A finished session's summary (session_summary.hpp).
#include "ankle/session/session_summary.hpp"

#include <algorithm>
#include <cmath>

namespace ankle::session {

SessionSummary summarize(control::SessionState outcome, const core::Plan& plan,
                         const std::vector<RepetitionReport>& repetitions, double duration_s,
                         int safety_events) {
  SessionSummary s;
  s.outcome = outcome;
  s.plan = plan.spec();
  s.planned_duration_s = plan.duration_s();
  s.repetitions = static_cast<int>(repetitions.size());
  s.duration_s = duration_s;
  s.safety_events = safety_events;
  double csf_sum = 0.0, sparc_sum = 0.0;
  int csf_n = 0, sparc_n = 0;
  const bool any_after_warmup =
      std::any_of(repetitions.begin(), repetitions.end(), [](const auto& r) { return !r.warmup; });
  for (const RepetitionReport& r : repetitions) {
    s.rom_positive_deg = std::max(s.rom_positive_deg, r.rom_positive_deg);
    s.rom_negative_deg = std::max(s.rom_negative_deg, r.rom_negative_deg);
    s.peak_force_n = std::max(s.peak_force_n, r.peak_force_n);
    s.max_tracking_error_mm = std::max(s.max_tracking_error_mm, r.max_tracking_error_mm);
    s.fluctuations += r.fluctuations;
    if (r.warmup && any_after_warmup) continue;
    csf_sum += r.constant_speed_fraction;
    ++csf_n;
    for (const double v : r.sparc) {
      if (!std::isfinite(v)) continue;
      sparc_sum += v;
      ++sparc_n;
    }
  }
  if (csf_n > 0) s.mean_constant_speed_fraction = csf_sum / csf_n;
  if (sparc_n > 0) s.mean_sparc = sparc_sum / sparc_n;
  return s;
}

}  // namespace ankle::session
