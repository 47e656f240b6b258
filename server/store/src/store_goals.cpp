// The clinic's name and normal ranges (one row per ROM direction, each with its source) and the
// patients' goals (a range or a torque in one direction of one ankle, by a date), as typed rows.
#include <sqlite3.h>

#include <algorithm>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using detail::Statement;
using detail::unix_now;

namespace {

core::Limit direction_of(const std::string& name, const char* what) {
  const auto limit = core::limit_from_string(name);
  if (!limit || static_cast<std::size_t>(*limit) >= core::kRomFields.size())
    throw StoreError(std::string(what) + ": unknown direction '" + name + "'");
  return *limit;
}

}  // namespace

std::vector<NormalRange> Store::normal_ranges() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT direction, deg, source, updated_by, updated_at FROM normal_ranges");
  std::vector<NormalRange> out;
  while (q.step())
    out.push_back({direction_of(q.text(0), "normal range"), q.optional_real(1), q.text(2),
                   q.text(3), q.real(4)});
  std::sort(out.begin(), out.end(), [](const NormalRange& a, const NormalRange& b) {
    return a.direction < b.direction;  // Limit order is kRomFields' order
  });
  return out;
}

void Store::set_normal_ranges(const std::vector<NormalRange>& ranges) {
  const std::lock_guard lock(mutex_);
  exec("BEGIN");
  try {
    Statement up(db_,
                 "UPDATE normal_ranges SET deg = ?, source = ?, updated_by = ?, updated_at = ? "
                 "WHERE direction = ?");
    for (const NormalRange& r : ranges) {
      up.reset();
      up.bind_all(r.deg, r.source, r.updated_by, r.updated_at > 0.0 ? r.updated_at : unix_now(),
                  std::string(core::to_string(r.direction)))
          .run();
    }
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
}

std::string Store::clinic_name() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT name FROM clinic WHERE id = 1");
  return q.step() ? q.text(0) : std::string();
}

void Store::set_clinic_name(const std::string& name, const std::string& by) {
  const std::lock_guard lock(mutex_);
  Statement up(db_, "UPDATE clinic SET name = ?, updated_by = ?, updated_at = ? WHERE id = 1");
  up.bind_all(name, by, unix_now()).run();
}

Goal Store::add_goal(const Goal& goal) {
  const std::lock_guard lock(mutex_);
  Statement ins(db_,
                "INSERT INTO goals(patient_id, direction, side, target_deg, target_torque_nm, "
                "due_date, note, created_by, created_at) VALUES(?,?,?,?,?,?,?,?,?)");
  Goal out = goal;
  out.created_at = goal.created_at > 0.0 ? goal.created_at : unix_now();
  exec("BEGIN");
  try {
    ins.bind_all(goal.patient_id, std::string(core::to_string(goal.direction)),
                 std::string(core::to_string(goal.side)), goal.target_deg, goal.target_torque_nm,
                 goal.due_date, goal.note, goal.created_by, out.created_at)
        .run();
    out.id = sqlite3_last_insert_rowid(db_);
    detail::record_patient_change(db_, goal.patient_id, goal.created_by);
    exec("COMMIT");
  } catch (...) {
    rollback();
    throw;
  }
  return out;
}

std::vector<Goal> Store::goals(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT id, direction, side, target_deg, target_torque_nm, due_date, note, "
              "created_by, created_at FROM goals WHERE patient_id = ? ORDER BY id");
  q.bind(1, patient_id);
  return q.rows([patient_id](const Statement& row) {
    Goal g;
    std::string direction, side_name;
    row.columns(g.id, direction, side_name, g.target_deg, g.target_torque_nm, g.due_date, g.note,
                g.created_by, g.created_at);
    g.patient_id = patient_id;
    g.direction = direction_of(direction, "goal");
    const auto side = core::side_from_string(side_name);
    if (!side) throw StoreError("goal " + std::to_string(g.id) + ": unknown side");
    g.side = *side;
    return g;
  });
}

bool Store::delete_goal(std::int64_t patient_id, std::int64_t goal_id) {
  const std::lock_guard lock(mutex_);
  Statement del(db_, "DELETE FROM goals WHERE id = ? AND patient_id = ?");
  exec("BEGIN");
  try {
    del.bind_all(goal_id, patient_id).run();
    const bool deleted = sqlite3_changes(db_) > 0;
    if (deleted) detail::record_patient_change(db_, patient_id, "");
    exec("COMMIT");
    return deleted;
  } catch (...) {
    rollback();
    throw;
  }
}

}  // namespace ankle::store
