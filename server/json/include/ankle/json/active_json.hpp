// Active programs (isometric, isokinetic; docs/training-modes.md) as the API's JSON: the input of
// POST /sessions (`active`, checked field by field, 400/422 naming the field; the bounds in words
// come from core::ActiveProgram), the spec document the store keeps, and each contraction's or
// stroke's result, in degrees and N·m.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/core/active_program.hpp"

namespace ankle::json {

/// The `active` object of POST /sessions as a spec, not yet validated against the patient.
[[nodiscard]] core::ActiveSpec active_from_json(const nlohmann::json& a);
/// The spec as its document (what active_from_json reads back).
[[nodiscard]] nlohmann::json active_spec(const core::ActiveSpec& s);
/// One result as the API shows it and the store keeps it (rounded to 0.01).
[[nodiscard]] nlohmann::json active_result(const core::ActiveResult& r);
[[nodiscard]] core::ActiveResult active_result_from_doc(const nlohmann::json& doc);

}  // namespace ankle::json
