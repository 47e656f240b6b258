// The device's rules the resources share: a plan is bounded and must stay inside the
// margin-narrowed limits (plans, sessions), a patient's limits only narrow the device's
// (patients, assessments), an assessment's program and the limits it runs under, and how a
// refused command reads in a 409.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ankle/core/active_program.hpp"
#include "ankle/core/assessment.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/metrics.hpp"
#include "ankle/core/plan.hpp"
#include "ankle/safety/supervisor.hpp"
#include "call.hpp"

namespace ankle::daemon::routes {

/// Why the loop refused a command, for a 409.
std::string state_conflict_message(const CommandResult& r);
/// Returns when `r` was accepted; else fails: 503 `device_refused` when the master refused the
/// device at boot (nothing can run until it is fixed and ankled restarted), 409 `wrong_state`
/// with state_conflict_message() otherwise.
void require_accepted(const DeviceService& device, const CommandResult& r);

/// The plan of `spec`, refused (422) when it is invalid or longer than `max_session_s`: the
/// length bounds every later sampling, metric and recording.
core::Plan build_plan(const core::PlanSpec& spec, double max_session_s);
/// The plan against the limits narrowed by the planning margin: the run-time check has
/// none, so a plan right at a limit would trip it on the servo's overshoot.
std::vector<core::TimedViolation> plan_violations(const core::Plan& plan,
                                                  const core::Kinematics& kin,
                                                  const safety::SafetyLimits& limits,
                                                  double margin_deg);
/// The 422 of a plan that leaves the limits, with its violations.
HttpResponse out_of_limits(const std::vector<core::TimedViolation>& violations);
/// The id of the patient /patients/{id}/... names; 404 unless it exists.
std::int64_t existing_patient_id(Call& c);
/// How a change of a patient's limits came about (its entry in the limit history) and whether
/// the therapist confirmed raising limits above their values before.
struct LimitRequest {
  std::string source = "edited";  ///< store::LimitOrigin::source
  std::optional<std::int64_t> session_id;
  std::optional<std::int64_t> restored_from;
  bool confirm_raise = false;
};
/// Merges `changes` (a PATCH body) into stored patient `before`, checks the result against the
/// device's limits and stores it (audited with the limits before and after, and the raises),
/// a change of the limits joining the patient's limit history; 409 while the patient's session
/// runs, and 409 `raise_unconfirmed` (naming each raise) when it raises a limit without
/// `request.confirm_raise`. Returns the stored patient.
store::Patient change_patient(Call& c, const store::Patient& before, const json& changes,
                              const LimitRequest& request = {});

/// An assessment session's program, refused (422, the field named) when the device cannot
/// run it.
core::Assessment build_assessment(const core::AssessmentSpec& spec, const ApiOptions& options,
                                  const safety::SafetyLimits& device);
/// An active session's program for `patient`'s ROM at the device's loop rate (its filters need
/// it), refused (422 invalid_active, the field named) when it does not fit it.
core::ActiveProgram build_active(const core::ActiveSpec& spec, const ApiOptions& options,
                                 double loop_rate_hz, const safety::SafetyLimits& patient,
                                 const core::PassiveTorqueCurve& passive = {});
/// The patient's assessments with a result, newest first: this robot's and those of the
/// clinic's other robots (docs/clinic.md, "History from every robot"; `robot` set).
std::vector<store::Session> patient_assessments(store::Store& store, std::int64_t patient_id);
/// The relaxed ankle's curve on `motion` from the patient's latest assessment of it that has
/// one (docs/training-modes.md), on whichever robot of the clinic it was made, or none.
core::PassiveTorqueCurve last_passive_curve(store::Store& store, std::int64_t patient_id,
                                            core::Motion motion);
/// The limits an assessment runs under: the patient's, with the device's ROM (or the
/// therapist's range ends) on the assessed axis so the assessment can find the patient's own
/// range there, and the torque bound of the assessment.
safety::SafetyLimits assessment_limits(const core::Assessment& a,
                                       const safety::SafetyLimits& patient,
                                       const safety::SafetyLimits& device, double margin_deg);

}  // namespace ankle::daemon::routes
