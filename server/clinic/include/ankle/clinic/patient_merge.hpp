// The clinic's rule for a patient changed on several robots (docs/clinic.md, "Patients across
// robots"). Every change names its stamp on the clinic's hybrid logical clock (core/hlc.hpp),
// the fields it changed and the stamp of the limits it replaced (the limits the robot had).
// - The pseudonym, the side and the goals: each field the last writer's, by stamp.
// - The limits (the six ROM limits and the force limit): a change made with the clinic's
//   current limits in view (its replaced stamp is theirs) applies as it is, a raise as well as
//   a lowering (a therapist of that robot made it, on those limits). A change made without
//   them (while apart) merges limit by limit, the more restrictive value winning, and the
//   result is stamped as a merge that no robot has seen, so that the next change of either
//   robot merges again until it has the merged limits (and a raise of them is confirmed there).
// - The same person registered on two robots while apart (two clinic ids, one pseudonym),
//   once a therapist confirmed it: one clinic patient, by the same rule as two changes made
//   apart (merge_same_person).
// Pure: the records service keeps both changes and the outcome (clinic_patients.cpp).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>

namespace ankle::clinic {

/// One clinic patient as merged so far.
struct ClinicPatient {
  /// pseudonym, affected_side, goals, rom_limits_deg, force_limit_n (a change's own names)
  nlohmann::json fields;
  /// Each field's stamp ("pseudonym", "affected_side", "goals", "limits"); the limits' stamp
  /// carries "merged": true where it stands for a merge of changes made apart.
  nlohmann::json clocks;
};

struct MergeOutcome {
  ClinicPatient merged;
  /// For the audit: {"applied": [fields taken], "kept": [fields a later change had set],
  /// "limits": "applied" | "merged" | "unchanged", "stricter_kept": [limits where the stored,
  /// more restrictive value stayed]}
  nlohmann::json outcome;
};

/// Throws std::invalid_argument (or a JSON error) for a change lacking a field of the record.
[[nodiscard]] MergeOutcome merge_patient_change(const std::optional<ClinicPatient>& current,
                                                const nlohmann::json& change);

/// `kept` and `other` as one clinic patient (the same person, confirmed so by a therapist):
/// the pseudonym, the side and the goals each the later stamp's; the limits limit by limit the
/// more restrictive, stamped as a merge no robot has seen ("merged": true, the later of the two
/// stamps). The outcome: {"fields": [fields taken from `other`], "stricter_kept": [limits where
/// `kept`'s value stayed], "stricter_taken": [limits taken from `other`]}. Throws as
/// merge_patient_change for a patient lacking a field or a stamp.
[[nodiscard]] MergeOutcome merge_same_person(const ClinicPatient& kept, const ClinicPatient& other);

}  // namespace ankle::clinic
