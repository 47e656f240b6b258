// The store's records (ankle/records/records.hpp) as the API's JSON documents, and back: the REST
// responses, and the store's document columns, which hold the same documents (without "id").
// One owner for each document's shape. The readers take documents the server wrote (stored, so
// once checked); the request parsers with their field errors are api_input.hpp.
#pragma once

#include <nlohmann/json.hpp>

#include "ankle/records/records.hpp"
#include "ankle/safety/supervisor.hpp"

namespace ankle::json {

/// {"id","pseudonym","display_name","rom_limits_deg": {six directions},"force_limit_n"}.
nlohmann::json patient(const store::Patient& p);
/// A stored patient document (its "id", if any, is ignored: the caller knows it).
store::Patient patient_from_doc(const nlohmann::json& doc);

/// {"id","patient_id","plan","created_at"}.
nlohmann::json plan_record(const store::PlanRecord& p);

/// A session as GET /sessions/{id} answers: with "updated_at", its repetitions and events.
nlohmann::json session(const store::Session& s);
/// A session as the lists answer: without "updated_at", repetitions and events.
nlohmann::json session_list_item(const store::Session& s);
nlohmann::json sessions(const std::vector<store::Session>& list);
/// A session's side, notes and pain as another robot's `session_notes` record names them
/// (docs/clinic.md: "side", "notes", "pain_before", "pain_after") into `s`; a field absent, or
/// not of its type, leaves `s`'s as it was.
void clinical_details_from_sample(const nlohmann::json& details, store::Session& s);

/// {"index",…,"max_tracking_error_mm"[,"ended_unix_s"]} (control_json.hpp repetition()).
nlohmann::json repetition(const store::Repetition& r);
store::Repetition repetition_from_doc(const nlohmann::json& doc);

/// The safety event as stored and as the "safety" notification carries it: the loop's event in
/// the API's units (the one conversion) and the session the loop had loaded.
store::SafetyEventRecord safety_event_record(const safety::SafetyEvent& e,
                                             std::optional<std::int64_t> session_id);
/// {"t_s","kind","value","limit","unit","action","leg"[,"cob_id"],"session_id"}.
nlohmann::json safety_event(const store::SafetyEventRecord& e);
nlohmann::json safety_events(const std::vector<store::SafetyEventRecord>& list);
store::SafetyEventRecord safety_event_from_doc(const nlohmann::json& doc);

}  // namespace ankle::json
