// Turns a session's telemetry into what a therapist reviews (docs/planning.md): per-repetition
// metrics from the measured motion (achieved ROM each way, peak force, constant-speed
// fraction, fluctuations, SPARC, LDLJ, tracking error) and the session's worst tracking
// error. Non-real-time: it runs on the consumer side of the telemetry ring and allocates.
#pragma once

#include <cstdint>
#include <vector>

#include "ankle/control/loop_types.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/plan.hpp"

namespace ankle::session {

struct RepetitionReport {
  int index = 0;  ///< plan cycle, 0-based
  bool warmup = false;
  bool paused = false;  ///< a pause interrupted it: the motion metrics describe that motion
  double t_start_s = 0.0, t_end_s = 0.0;  ///< loop time
  double rom_positive_deg = 0.0;          ///< largest measured angle in the + direction
  double rom_negative_deg = 0.0;          ///< and in the − direction (magnitude)
  double peak_force_n = 0.0;              ///< largest |force| on any leg
  double constant_speed_fraction = 0.0;
  int fluctuations = 0;
  std::vector<double> sparc, ldlj;  ///< per excursion
  double max_tracking_error_mm = 0.0;
};

class SessionRecorder {
 public:
  /// `rate_hz`: the loop rate the samples come at.
  SessionRecorder(const core::Plan& plan, const core::Kinematics& kinematics, double rate_hz);

  /// Feeds one sample of this session, in order. Returns true when it completed a repetition
  /// (then last_repetition() is its report).
  bool add(const control::TelemetrySample& s);
  [[nodiscard]] const RepetitionReport& last_repetition() const { return repetitions_.back(); }
  [[nodiscard]] const std::vector<RepetitionReport>& repetitions() const { return repetitions_; }
  [[nodiscard]] double max_tracking_error_mm() const noexcept { return max_tracking_error_mm_; }

 private:
  void finish_repetition();
  const core::Plan& plan_;
  const core::Kinematics& kinematics_;
  double rate_hz_;
  std::vector<double> cycle_end_s_;  ///< plan time each cycle ends at
  int current_ = -1;
  std::vector<double> angle_;
  double first_plan_t_s_ = 0.0, last_plan_t_s_ = 0.0;
  RepetitionReport building_;
  std::vector<RepetitionReport> repetitions_;
  double max_tracking_error_mm_ = 0.0;
};

}  // namespace ankle::session
