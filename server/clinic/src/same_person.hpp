// The same pseudonym registered on two robots while apart (docs/clinic.md, "The same pseudonym
// on two robots"): a therapist's confirmation that the two clinic patients are one person, from
// a robot's outbox, merges them in the records database (ankle/clinic/patient_merge.hpp's
// merge_same_person), in one transaction, kept as the change it is.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <pqxx/connection>

#include "ankle/clinic/records_writer.hpp"

namespace ankle::clinic {

/// The outbox topic of a therapist's confirmation (server/store's store_clinic_same.cpp):
/// {"clinic_id", "other" (each {"origin_instance", "local_id"}), "hlc", "changed_by"}.
inline constexpr const char* kSamePersonTopic = "clinic_patient_same_person";

/// Prepares the statements on `connection` (RecordsWriter::prepare).
void prepare_same_person(pqxx::connection& connection);

/// The confirmation kept once by (robot, outbox sequence) in clinic_patient_changes, with its
/// outcome: the two merged into the one the clinic had first ({"same_person": "merged",
/// "kept", "merged", ...}), or why not ({"same_person": "refused", "why"}: one of them merged
/// already, or their pseudonyms differ now). inserted, duplicate or conflict as
/// write_patient_change; throws std::invalid_argument when neither patient is known.
WriteResult write_same_person(pqxx::connection& connection, std::int64_t device, std::int64_t seq,
                              const nlohmann::json& confirmation);

}  // namespace ankle::clinic
