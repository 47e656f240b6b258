// A patient's limit history: every change of the limits (creation, an edit, an assessment's
// result, a return to an earlier entry) kept with who made it, where it came from and which
// limits it raised, so that a therapist can go back and the clinic's records show each
// confirmed raise. The limits are stored as the patient's document of the moment.
#include <sqlite3.h>

#include <sstream>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {
namespace {

using detail::Statement;

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names)
    out += (out.empty() ? "" : ",") + n;
  return out;
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

void bind_id(Statement& q, int i, const std::optional<std::int64_t>& id) {
  if (id) {
    q.bind(i, *id);
  } else {
    q.bind_null(i);
  }
}

constexpr const char* kColumns =
    "SELECT id, patient_id, at, username, source, session_id, restored_from, doc, raised "
    "FROM limit_changes ";

LimitChange read_change(const Statement& q) {
  LimitChange c;
  c.id = q.integer(0);
  c.patient_id = q.integer(1);
  c.at = q.real(2);
  c.origin.username = q.text(3);
  c.origin.source = q.text(4);
  if (!q.is_null(5)) c.origin.session_id = q.integer(5);
  if (!q.is_null(6)) c.origin.restored_from = q.integer(6);
  const Patient p = detail::read_patient(c.patient_id, q.text(7));
  c.rom = p.rom;
  c.force_limit_n = p.force_limit_n;
  c.origin.raised = split(q.text(8));
  return c;
}

}  // namespace

void detail::insert_limit_change(sqlite3* db, const Patient& p, const LimitOrigin& origin) {
  Statement ins(db,
                "INSERT INTO limit_changes(patient_id, at, username, source, session_id, "
                "restored_from, doc, raised) VALUES(?,?,?,?,?,?,?,?)");
  ins.bind(1, p.id).bind(2, unix_now()).bind(3, origin.username).bind(4, origin.source);
  bind_id(ins, 5, origin.session_id);
  bind_id(ins, 6, origin.restored_from);
  ins.bind(7, patient_doc(p)).bind(8, joined(origin.raised)).run();
}

std::vector<LimitChange> Store::limit_changes(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, (std::string(kColumns) + "WHERE patient_id = ? ORDER BY id DESC").c_str());
  q.bind(1, patient_id);
  std::vector<LimitChange> out;
  while (q.step())
    out.push_back(read_change(q));
  return out;
}

std::optional<LimitChange> Store::limit_change(std::int64_t id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_, (std::string(kColumns) + "WHERE id = ?").c_str());
  if (!q.bind(1, id).step()) return std::nullopt;
  return read_change(q);
}

}  // namespace ankle::store
