// The range-of-motion assessment's JSON (docs/api.md, "Assessments"): what a therapist asks for,
// a direction's result and the whole result with its torque–angle curves, in API units (degrees,
// N·m). One owner for the format, in and out, shared by the REST API, the WebSocket and DDS.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ankle/core/assessment.hpp"
#include "ankle/records/records.hpp"

namespace ankle::json {

/// The assessment of a request body; throws ApiError naming the field (wrong type 400, missing
/// or out of range 422). The device's own bounds are checked when it is built (PlanError).
core::AssessmentSpec assessment_from_json(const nlohmann::json& a);

/// {"motion","speed_deg_s","torque_threshold_nm","directions","max_positive_deg",
/// "max_negative_deg"} (the last two null when not set).
nlohmann::json assessment_spec(const core::AssessmentSpec& spec);

/// {"direction": "plantarflexion" ..., "sign", "reached_deg", "resistance_nm", "stop"}.
nlohmann::json direction_result(const core::DirectionResult& r, core::Motion motion);

/// One point of a torque–angle curve: the angle reached (a magnitude) and the resistance there.
struct CurvePoint {
  double angle_rad = 0.0;
  double resistance_nm = 0.0;
};

/// The result as recorded: each direction's and the curves in degrees, rounded to 0.01 (the one
/// conversion); `outcome` is the session's end (completed, stopped or aborted).
store::AssessmentResult assessment_record(const core::AssessmentSpec& spec,
                                          const std::vector<core::DirectionResult>& results,
                                          const std::array<std::vector<CurvePoint>, 2>& curves,
                                          control::SessionState outcome);

/// The result stored with the patient: {"motion", "torque_threshold_nm", "speed_deg_s",
/// "outcome", "directions": [result ...], "curves": {"<direction>": [[angle_deg, resistance_nm],
/// ...]}}.
nlohmann::json assessment_result(const store::AssessmentResult& r);
/// A stored result document.
store::AssessmentResult assessment_result_from_doc(const nlohmann::json& doc);

/// The result an `Assessment` DDS sample's JSON carries (its outbox record's, with `curves`:
/// docs/clinic.md "History from every robot"; each direction by its name), for another robot of
/// the clinic and the clinic's records. Throws std::invalid_argument (or nlohmann's) when it
/// is not one.
store::AssessmentResult assessment_result_from_sample(const nlohmann::json& sample);

/// The name of direction `sign` of `motion` ("plantarflexion" for +1 of
/// plantarflexion_dorsiflexion).
[[nodiscard]] std::string direction_name(core::Motion motion, int sign);

}  // namespace ankle::json
