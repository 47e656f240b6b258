// A patient's FHIR R4 export from the clinic's central record (docs/clinic.md, "The clinic view:
// its JSON"): their sessions on every robot, read from the records database and built by the
// robot's own builder (ankle/json/fhir.hpp), the same resources and profile, each session by its
// robot's identifiers. The patient by pseudonym only: no name ever reaches the records.
#pragma once

#include <optional>
#include <pqxx/connection>
#include <string>

namespace ankle::clinic {

/// The Bundle's JSON of the patient called `pseudonym` (normalised), or none when no robot has
/// recorded a session of them and the clinic has no such patient; `exported_at` in Unix s.
[[nodiscard]] std::optional<std::string> clinic_fhir_bundle(pqxx::connection& connection,
                                                            const std::string& pseudonym,
                                                            double exported_at);

}  // namespace ankle::clinic
