// What an active session (docs/training-modes.md) measured beyond each contraction's or stroke's
// numbers, which the control loop reports itself (core::ActiveResult): the curve of each
// contraction or stroke, built from the session's telemetry as it comes, and the session's
// summary per direction with the agonist/antagonist ratio. Both feed the store, the API, the
// WebSocket and DDS alike. Non-real-time: it runs on the consumer side of the telemetry ring and
// allocates.
#pragma once

#include <optional>
#include <vector>

#include "ankle/control/loop_types.hpp"
#include "ankle/core/active_program.hpp"

namespace ankle::session {

/// One point of a contraction's or stroke's curve, in the recording's units: the time since
/// its start on the program's clock (TelemetrySample::plan_t_s, the clock of the result's
/// duration_s: it stands still while paused and runs slow in a pause's ramp or a restart after
/// a stalled host), the measured angle on the program's axis and the patient's torque in the
/// direction asked (positive: pushing as asked, as the result's peak).
struct ActiveCurvePoint {
  double t_s = 0.0;
  double angle_deg = 0.0;
  double torque_nm = 0.0;
};
using ActiveCurve = std::vector<ActiveCurvePoint>;

/// A finished curve and the result it belongs to (core::ActiveResult's index and sign).
struct FinishedCurve {
  int index = 0;
  int sign = 1;
  ActiveCurve curve;
};

/// Builds the curves from the samples of one active session. An isokinetic stroke's curve is
/// its torque–angle curve, a point each kAngleStepDeg of the stroke's way (the ramps included);
/// an isometric contraction's is its torque–time curve, a point each kTimeStepS.
class ActiveCurveRecorder {
 public:
  static constexpr double kAngleStepDeg = 0.25;
  static constexpr double kTimeStepS = 0.05;

  /// `spec`: the session's program (its axis, kind and an isokinetic range).
  explicit ActiveCurveRecorder(const core::ActiveSpec& spec);

  /// Feeds one sample of the session, in order. Returns the curve the sample ended (the sample
  /// is past its contraction or stroke), if any.
  [[nodiscard]] std::optional<FinishedCurve> add(const control::TelemetrySample& s);
  /// The curve under way, if any (a session that ended during a contraction or stroke).
  [[nodiscard]] std::optional<FinishedCurve> finish();

 private:
  core::ActiveSpec spec_;
  int axis_;
  bool open_ = false;
  FinishedCurve building_;
  double start_t_s_ = 0.0;
};

/// What one direction of an active session measured: its best peak (N·m, in the direction
/// asked), the work of its strokes (isokinetic, J) and how many contractions or strokes.
struct DirectionSummary {
  int count = 0;
  double best_peak_nm = 0.0;
  double work_j = 0.0;
  bool at_device_limit = false;  ///< the best peak was the device's, not the patient's
};

/// The session's summary: per direction, and the agonist/antagonist ratio, the positive
/// direction's best peak over the negative one's (for plantar-/dorsiflexion the plantarflexors
/// over the dorsiflexors), when both directions were tested and both peaks reach
/// kRatioMinPeakNm (below it the ratio would be one of the estimate's noise, not of strength).
inline constexpr double kRatioMinPeakNm = 1.0;
struct ActiveSummary {
  DirectionSummary positive, negative;
  std::optional<double> agonist_antagonist_ratio;
};

[[nodiscard]] ActiveSummary summarize_active(const std::vector<core::ActiveResult>& results);

}  // namespace ankle::session
