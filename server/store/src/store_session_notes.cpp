// A session's clinical details leave the robot (docs/clinic.md, "A session's side, notes and
// pain"): the ankle it trains, the therapist's notes and the pain before and after, which no
// DDS topic carries. They change after the session's summary was published (the notes are
// written when it ended), and a sample is first-write-wins in the records database, so they
// leave on their own: a `session_notes` record in the outbox, in the change's own transaction,
// at the session's creation and at each change. The records service keeps the newest by the
// outbox's sequence number, which only grows.
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "store_internal.hpp"

namespace ankle::store::detail {

using nlohmann::json;

void record_session_notes(sqlite3* db, std::int64_t session_id) {
  Statement q(db,
              "SELECT s.side, s.notes, s.pain_before, s.pain_after, p.pseudonym FROM sessions "
              "AS s JOIN patients AS p ON p.id = s.patient_id WHERE s.id = ?");
  if (!q.bind(1, session_id).step()) return;
  std::optional<std::string> side, notes;
  std::optional<std::int64_t> pain_before, pain_after;
  std::string pseudonym;
  q.columns(side, notes, pain_before, pain_after, pseudonym);
  const auto number = [](const std::optional<std::int64_t>& v) {
    return v ? json(*v) : json(nullptr);
  };
  const json record = {{"session_id", session_id},           {"patient_pseudonym", pseudonym},
                       {"side", side.value_or("unknown")},   {"notes", notes.value_or("")},
                       {"pain_before", number(pain_before)}, {"pain_after", number(pain_after)}};
  Statement ins(db, "INSERT INTO outbox(topic, sample, created_at) VALUES(?,?,?)");
  ins.bind_all(std::string(kSessionNotesTopic), record.dump(), unix_now()).run();
}

}  // namespace ankle::store::detail
