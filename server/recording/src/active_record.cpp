// An active session's curves and summary (active_record.hpp).
#include "ankle/recording/active_record.hpp"

#include "ankle/core/units.hpp"

namespace ankle::session {
namespace {

/// The contraction or stroke a sample belongs to, if any: its result's index and sign.
struct Segment {
  int index = 0;
  int sign = 0;
};

}  // namespace

ActiveCurveRecorder::ActiveCurveRecorder(const core::ActiveSpec& spec)
    : spec_(spec), axis_(core::axis_of(spec.motion)) {}

std::optional<FinishedCurve> ActiveCurveRecorder::add(const control::TelemetrySample& s) {
  const auto a = static_cast<std::size_t>(axis_);
  const double planned_deg = core::rad_to_deg(s.planned_pose_rad[a]);
  std::optional<Segment> now;
  if (s.active && s.active_phase == core::ActivePhase::contraction && s.push_sign != 0) {
    now = Segment{s.active_index, s.push_sign};
  } else if (s.active && s.active_phase == core::ActivePhase::stroke) {
    // The stroke's direction of motion: the positive one starts at the range's negative end,
    // the negative one at its positive end, and the planned rate turns at the change from one
    // to the other (push_sign alone cannot tell: concentric one way, eccentric the other).
    const double rate = s.planned_rate_rad_s[a];
    int sign = 0;
    if (open_ && building_.index == s.active_index)
      sign = rate * building_.sign < 0.0 ? -building_.sign : building_.sign;
    else {
      const core::IsokineticSpec& k = spec_.isokinetic;
      const double middle_deg = core::rad_to_deg((k.positive_rad - k.negative_rad) / 2.0);
      sign = planned_deg < middle_deg ? 1 : -1;
    }
    now = Segment{s.active_index, sign};
  }
  std::optional<FinishedCurve> ended;
  if (open_ && (!now || now->index != building_.index || now->sign != building_.sign))
    ended = finish();
  if (!now) return ended;
  if (!open_) {
    open_ = true;
    building_ = FinishedCurve{now->index, now->sign, {}};
    start_t_s_ = s.plan_t_s;
  }
  const double push = static_cast<double>(s.push_sign) * s.patient_torque_nm;
  const ActiveCurvePoint p{s.plan_t_s - start_t_s_, core::rad_to_deg(s.measured_pose_rad[a]), push};
  ActiveCurve& c = building_.curve;
  const bool isokinetic = s.active_phase == core::ActivePhase::stroke;
  const bool due = c.empty() || (isokinetic ? building_.sign * (p.angle_deg - c.back().angle_deg) >=
                                                  kAngleStepDeg
                                            : p.t_s - c.back().t_s >= kTimeStepS - 1e-9);
  if (due) c.push_back(p);
  return ended;
}

std::optional<FinishedCurve> ActiveCurveRecorder::finish() {
  if (!open_) return std::nullopt;
  open_ = false;
  return std::move(building_);
}

ActiveSummary summarize_active(const std::vector<core::ActiveResult>& results) {
  ActiveSummary out;
  for (const core::ActiveResult& r : results) {
    DirectionSummary& d = r.sign > 0 ? out.positive : out.negative;
    if (d.count == 0 || r.peak_nm > d.best_peak_nm) {
      d.best_peak_nm = r.peak_nm;
      d.at_device_limit = r.at_device_limit;
    }
    d.work_j += r.work_j;
    ++d.count;
  }
  if (out.positive.count > 0 && out.negative.count > 0 &&
      out.positive.best_peak_nm >= kRatioMinPeakNm && out.negative.best_peak_nm >= kRatioMinPeakNm)
    out.agonist_antagonist_ratio = out.positive.best_peak_nm / out.negative.best_peak_nm;
  return out;
}

}  // namespace ankle::session
