// A clinic patient's history from every robot (docs/clinic.md, "History from every robot"):
// their session summaries and assessments in the records database, by pseudonym, carried to the
// robots in the ClinicPatient record (`history`), so that a robot shows what the patient did on
// the others and takes their last assessment from whichever robot made it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <pqxx/connection>
#include <string>
#include <utility>
#include <vector>

namespace ankle::clinic {

/// How much of a patient's history travels at most: their newest sessions and assessments (a
/// ClinicPatient sample stays within one datagram, fit_history; the clinic view has the whole
/// record).
inline constexpr int kHistorySessions = 30;
inline constexpr int kHistoryAssessments = 10;

/// `record_json` (a ClinicPatient record) with `history`: {"sessions": [...], "assessments":
/// [...], "omitted": {"sessions": n, "assessments": m}}, newest first, each {"store_instance",
/// "device_id", "session_id", "sample"} with the robot's SessionSummary or Assessment sample;
/// only the newest assessment of each motion keeps its torque-angle `curves`. The whole is at
/// most dds::kMaxSampleTextBytes (fit_history).
[[nodiscard]] std::string with_history(pqxx::connection& connection, const std::string& pseudonym,
                                       const std::string& record_json);

/// `record` with `history` ({"sessions", "assessments"}, each newest first) cut to the newest
/// entries of the two that fit in `max_bytes` with the record, in the order they were made
/// (a sample's `started_unix_s`); the first that does not fit and every older one are left out
/// and counted in `history.omitted`. A record too long even without a history gets none.
/// Returns the record's JSON text, at most `max_bytes` long unless the record alone is longer.
[[nodiscard]] std::string fit_history(nlohmann::json record, const nlohmann::json& history,
                                      std::size_t max_bytes);

/// The clinic ids (origin instance, local id) of the clinic patients called `pseudonym`.
[[nodiscard]] std::vector<std::pair<std::string, std::int64_t>> clinic_ids_of(
    pqxx::connection& connection, const std::string& pseudonym);

/// The pseudonym whose history an inserted outbox record (an OutboxRecord's JSON) adds to: a
/// SessionSummary's or an Assessment's patient, else "".
[[nodiscard]] std::string history_pseudonym(const std::string& record_topic,
                                            const std::string& record_sample_json);

}  // namespace ankle::clinic
