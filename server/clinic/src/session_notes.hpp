// A robot's `session_notes` outbox record (docs/clinic.md, "A session's side, notes and pain")
// into the session's row: its ankle, the therapist's notes and the pain before and after, which
// no DDS topic carries and which change after the session ended.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <pqxx/connection>
#include <pqxx/transaction>

#include "ankle/clinic/records_writer.hpp"

namespace ankle::clinic {

/// The outbox topic of a session's side, notes and pain (server/store's store_session_notes.cpp).
inline constexpr const char* kSessionNotesTopic = "session_notes";

/// Prepares the statements on `connection` (RecordsWriter::prepare).
void prepare_session_notes(pqxx::connection& connection);

/// Makes the session's row if it is the first of its samples to arrive, then keeps `sample`'s
/// side, notes and pain when `seq` (the robot's outbox sequence) is newer than those it holds:
/// inserted when the session is in its patient's history (its summary or assessment is here:
/// the patient is to be published again), updated when not yet, else duplicate (a resend, or an
/// older change arriving after a newer one). Throws pqxx's check_violation for notes beyond the
/// robot's bound or a pain outside 0–10.
WriteResult write_session_notes(pqxx::work& w, std::int64_t device, std::int64_t seq,
                                const nlohmann::json& sample);

}  // namespace ankle::clinic
