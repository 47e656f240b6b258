// The clinic's patients come back to the robot (docs/clinic.md, "Patients across robots"): the
// records service's merged record of a patient (ClinicPatient) is imported here, on the DDS
// listener's thread, never the control loop's. A patient of another robot is made by
// pseudonym (no name). A field the clinic has a later stamp for is taken. The clinic's limits
// lower this robot's at once, limit by limit; a limit the clinic has higher is held as a raise
// for a therapist to confirm (clinic_pending_raises). A session already running keeps the
// limits it started with (the engine took them at its start). The import is no change of this
// robot's: its clinic state follows (store_clinic.cpp compares the next change with it), so
// nothing goes back out.
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

#include "ankle/core/hlc.hpp"
#include "ankle/json/core_json.hpp"
#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {

using detail::Statement;
using detail::unix_now;
using nlohmann::json;

namespace {

constexpr const char* kClinicUser = "clinic";

core::Hlc hlc_of(const json& j) {
  return {j.at("physical_ms").get<std::int64_t>(), j.at("counter").get<std::int64_t>(),
          j.at("instance").get<std::string>()};
}

/// The patient's document (without name) made from the clinic's fields and `name`.
json patient_doc_of(const json& fields, const std::string& name) {
  return {{"pseudonym", fields.at("pseudonym")},
          {"display_name", name},
          {"rom_limits_deg", fields.at("rom_limits_deg")},
          {"force_limit_n", fields.at("force_limit_n")},
          {"affected_side", fields.at("affected_side")}};
}

void replace_goals(sqlite3* db, std::int64_t patient_id, const json& goals) {
  Statement del(db, "DELETE FROM goals WHERE patient_id = ?");
  del.bind(1, patient_id).run();
  Statement ins(db,
                "INSERT INTO goals(patient_id, direction, side, target_deg, target_torque_nm, "
                "due_date, note, created_by, created_at) VALUES(?,?,?,?,?,?,?,?,?)");
  for (const json& g : goals) {
    const auto number = [&](const char* key) {
      return g.at(key).is_null() ? std::optional<double>() : g.at(key).get<double>();
    };
    ins.bind_all(patient_id, g.at("direction").get<std::string>(), g.at("side").get<std::string>(),
                 number("target_deg"), number("target_torque_nm"),
                 g.at("due_date").get<std::string>(), g.at("note").get<std::string>(),
                 std::string(kClinicUser), unix_now())
        .run();
    ins.reset();
  }
}

/// This store's clock moved past the clinic's latest stamp (core::hlc_receive).
void receive_stamps(sqlite3* db, const json& clocks, const std::string& instance) {
  core::Hlc last;
  {
    Statement q(db, "SELECT physical_ms, counter FROM clinic_clock WHERE id = 1");
    if (!q.step()) throw StoreError("the database has no clinic clock");
    q.columns(last.physical_ms, last.counter);
  }
  core::Hlc latest = last;
  for (const auto& [field, stamp] : clocks.items())
    latest = std::max(latest, hlc_of(stamp));
  const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  const core::Hlc next = core::hlc_receive(last, latest, now_ms, instance);
  Statement up(db, "UPDATE clinic_clock SET physical_ms = ?, counter = ? WHERE id = 1");
  up.bind_all(next.physical_ms, next.counter).run();
}

/// The limits of `theirs` below `ours` lower `ours` now; those above are returned (raised).
json lower_limits(json& ours, const json& theirs, json& lowered) {
  json raised = json::array();
  const auto one = [&](json& mine, const json& clinic, const std::string& name) {
    if (clinic.get<double>() < mine.get<double>()) {
      mine = clinic;
      lowered.push_back(name);
    } else if (clinic.get<double>() > mine.get<double>()) {
      raised.push_back(name);
    }
  };
  for (auto& [direction, value] : ours["rom_limits_deg"].items())
    one(value, theirs.at("rom_limits_deg").at(direction), direction);
  one(ours["force_limit_n"], theirs.at("force_limit_n"), "force_limit_n");
  return raised;
}

/// The limits of `fields` above this device's `ceiling` lowered to it (another robot, maybe
/// another model, may allow more): [{"limit", "clinic", "device"}].
json clamp_to_ceiling(json& fields, const LimitCeiling& ceiling) {
  json clamped = json::array();
  const auto one = [&](json& value, double device, const std::string& name) {
    if (value.get<double>() <= device) return;
    clamped.push_back({{"limit", name}, {"clinic", value}, {"device", device}});
    value = device;
  };
  for (const core::RomField& f : core::kRomFields) {
    const std::string name(core::to_string(f.limit));
    one(fields.at("rom_limits_deg").at(name), ankle::json::rounded_degrees(ceiling.rom.*f.member),
        name);
  }
  one(fields.at("force_limit_n"), ceiling.force_limit_n, "force_limit_n");
  return clamped;
}

/// `state`'s record of the clamped limits: kept while there are some.
void keep_clamped(json& state, const json& clamped) {
  if (clamped.empty()) {
    state.erase("clamped");
  } else {
    state["clamped"] = clamped;
  }
}

}  // namespace

Store::ClinicImport Store::import_clinic_patient(const std::string& origin_instance,
                                                 std::int64_t local_id,
                                                 const std::string& record_json,
                                                 const LimitCeiling& ceiling) {
  const std::lock_guard lock(mutex_);
  json record;
  detail::read_stored("a clinic patient", [&] { record = json::parse(record_json); });
  json fields = record.at("fields");
  json clamped;
  detail::read_stored("a clinic patient", [&] { clamped = clamp_to_ceiling(fields, ceiling); });
  const json& clocks = record.at("clocks");
  const std::string origin_device = record.value("origin_device", std::string());
  const std::string instance = detail::store_instance(db_);
  exec("BEGIN IMMEDIATE");
  try {
    // The record here becomes the clinic patient `target`'s (docs/clinic.md, "The same
    // pseudonym on two robots"): its name, sessions and history stay, its flags go; audited.
    const auto repoint_to_clinic_patient = [&](std::int64_t patient, const json& target) {
      std::optional<std::string> was_origin;
      std::optional<std::int64_t> was_local;
      std::string state_text;
      {
        Statement q(db_,
                    "SELECT clinic_origin, clinic_local_id, coalesce(clinic_state, '{}') FROM "
                    "patients WHERE id = ?");
        (void)q.bind(1, patient).step();
        q.columns(was_origin, was_local, state_text);
      }
      json state;
      detail::read_stored("patient " + std::to_string(patient),
                          [&] { state = json::parse(state_text); });
      if (!was_origin) state["registered_here"] = true;
      state.erase("possible_duplicates");
      state.erase("same_person_confirmed");
      Statement up(db_,
                   "UPDATE patients SET clinic_origin = ?, clinic_local_id = ?, clinic_state = ? "
                   "WHERE id = ?");
      up.bind_all(target.at("origin_instance").get<std::string>(),
                  target.at("local_id").get<std::int64_t>(), state.dump(), patient)
          .run();
      const json was = {{"origin_instance", was_origin.value_or(instance)},
                        {"local_id", was_local.value_or(patient)}};
      insert_audit({0, 0.0, kClinicUser, "", "patient.clinic_same_person",
                    "patient/" + std::to_string(patient), "ok",
                    json{{"was", was}, {"now", target}}.dump()});
    };
    std::optional<std::int64_t> id =
        detail::clinic_patient_here(db_, instance, origin_instance, local_id);
    // The same person as another clinic patient, merged by the clinic: the record here (if
    // any) is that one's from now on; the merged patient's record brings its fields.
    const json merged_into = record.value("merged_into", json());
    if (!merged_into.is_null()) {
      if (id) repoint_to_clinic_patient(*id, merged_into);
      receive_stamps(db_, clocks, instance);
      exec("COMMIT");
      return id ? ClinicImport::updated : ClinicImport::unchanged;
    }
    for (const json& from : record.value("merged_from", json::array())) {
      if (id) break;
      id = detail::clinic_patient_here(db_, instance, from.at("origin_instance").get<std::string>(),
                                       from.at("local_id").get<std::int64_t>());
      if (id)
        repoint_to_clinic_patient(*id,
                                  {{"origin_instance", origin_instance}, {"local_id", local_id}});
    }
    const json duplicates = record.value("possible_duplicates", json::array());
    const std::string pseudonym = fields.at("pseudonym").get<std::string>();
    const auto pseudonym_taken = [&](std::int64_t other_than) {
      Statement q(db_, "SELECT 1 FROM patients WHERE pseudonym = ? AND id <> ?");
      return q.bind_all(pseudonym, other_than).step();
    };
    AuditEntry audit{0, 0.0, kClinicUser, "", "patient.clinic_import", "", "ok", ""};
    ClinicImport result = ClinicImport::unchanged;
    if (!id) {
      // A patient of this store the clinic still has but this store no longer: nothing.
      if (origin_instance == instance) {
        exec("COMMIT");
        return ClinicImport::unchanged;
      }
      if (pseudonym_taken(0)) {
        exec("COMMIT");
        return ClinicImport::pseudonym_taken;
      }
      const json doc = patient_doc_of(fields, "");
      Statement ins(db_,
                    "INSERT INTO patients(pseudonym, doc, created_at, clinic_origin, "
                    "clinic_local_id) VALUES(?,?,?,?,?)");
      ins.bind_all(pseudonym, doc.dump(), unix_now(), origin_instance, local_id).run();
      id = sqlite3_last_insert_rowid(db_);
      const Patient p = detail::read_patient(*id, doc.dump());
      LimitOrigin origin;
      origin.username = kClinicUser;
      origin.source = "clinic";
      detail::insert_limit_change(db_, p, origin);
      replace_goals(db_, *id, fields.at("goals"));
      json state = {{"fields", fields},
                    {"clocks", clocks},
                    {"limits_hlc", clocks.at("limits")},
                    {"origin_device", origin_device}};
      if (!duplicates.empty()) state["possible_duplicates"] = duplicates;
      keep_clamped(state, clamped);
      Statement up(db_, "UPDATE patients SET clinic_state = ? WHERE id = ?");
      up.bind_all(state.dump(), *id).run();
      json detail = {{"created", pseudonym}, {"from", origin_device}};
      if (!clamped.empty()) detail["clamped"] = clamped;
      audit.detail = detail.dump();
      result = ClinicImport::created;
    } else {
      std::string doc_text, state_text;
      {
        Statement q(db_, "SELECT doc, coalesce(clinic_state, '{}') FROM patients WHERE id = ?");
        (void)q.bind(1, *id).step();
        q.columns(doc_text, state_text);
      }
      json doc, state;
      detail::read_stored("patient " + std::to_string(*id), [&] {
        doc = json::parse(doc_text);
        state = json::parse(state_text);
      });
      json local_clocks = state.value("clocks", json::object());
      json ours = state.contains("fields") ? state["fields"] : json::object();
      json taken = json::array();
      // The clinic's newer pseudonym when another patient of this robot has it: kept as it was
      // here, and said so (ClinicLink::pseudonym_taken), until that one is renamed.
      std::string name_taken;
      for (const char* field : {"pseudonym", "affected_side", "goals"}) {
        if (!clocks.contains(field)) continue;
        if (local_clocks.contains(field) && hlc_of(clocks[field]) <= hlc_of(local_clocks[field]))
          continue;
        if (std::string(field) == "pseudonym" && pseudonym_taken(*id)) {
          name_taken = pseudonym;
          continue;
        }
        ours[field] = fields.at(field);
        local_clocks[field] = clocks[field];
        taken.push_back(field);
      }
      // The limits: unless this robot has them already, or a change of its own is on its way.
      json lowered = json::array(), raised = json::array();
      const json local_limits = state.value("limits_hlc", json());
      const bool own_newer = !local_limits.is_null() &&
                             local_limits.value("instance", std::string()) == instance &&
                             hlc_of(clocks.at("limits")) < hlc_of(local_limits);
      json limits = {{"rom_limits_deg", doc.at("rom_limits_deg")},
                     {"force_limit_n", doc.at("force_limit_n")}};
      json limits_hlc = local_limits;
      if (clocks.at("limits") != local_limits && !own_newer) {
        raised = lower_limits(limits, fields, lowered);
        if (raised.empty()) limits_hlc = clocks.at("limits");  // the clinic's, now in view
      }
      {
        Statement del(db_, "DELETE FROM clinic_pending_raises WHERE patient_id = ?");
        del.bind(1, *id).run();
      }
      if (!raised.empty()) {
        Statement ins(db_,
                      "INSERT INTO clinic_pending_raises(patient_id, doc, raised, limits_hlc, "
                      "received_at) VALUES(?,?,?,?,?)");
        ins.bind_all(*id,
                     json{{"rom_limits_deg", fields.at("rom_limits_deg")},
                          {"force_limit_n", fields.at("force_limit_n")}}
                         .dump(),
                     raised.dump(), clocks.at("limits").dump(), unix_now())
            .run();
      }
      if (!taken.empty() || !lowered.empty()) {
        json new_doc = doc;
        for (const char* field : {"pseudonym", "affected_side"})
          if (ours.contains(field)) new_doc[field] = ours[field];
        new_doc["rom_limits_deg"] = limits["rom_limits_deg"];
        new_doc["force_limit_n"] = limits["force_limit_n"];
        Statement up(db_, "UPDATE patients SET pseudonym = ?, doc = ? WHERE id = ?");
        up.bind_all(new_doc.at("pseudonym").get<std::string>(), new_doc.dump(), *id).run();
        if (std::find(taken.begin(), taken.end(), "goals") != taken.end())
          replace_goals(db_, *id, fields.at("goals"));
        if (!lowered.empty()) {
          LimitOrigin origin;
          origin.username = kClinicUser;
          origin.source = "clinic";
          detail::insert_limit_change(db_, detail::read_patient(*id, new_doc.dump()), origin);
        }
        result = ClinicImport::updated;
      }
      ours["rom_limits_deg"] = limits["rom_limits_deg"];
      ours["force_limit_n"] = limits["force_limit_n"];
      state["fields"] = ours;
      state["clocks"] = local_clocks;
      state["limits_hlc"] = limits_hlc;
      if (!origin_device.empty() && origin_instance != instance)
        state["origin_device"] = origin_device;
      const bool name_changed = state.value("pseudonym_taken", std::string()) != name_taken;
      if (name_taken.empty())
        state.erase("pseudonym_taken");
      else
        state["pseudonym_taken"] = name_taken;
      const bool flag_changed = state.value("possible_duplicates", json::array()) != duplicates;
      if (duplicates.empty()) {
        state.erase("possible_duplicates");
        state.erase("same_person_confirmed");
      } else {
        state["possible_duplicates"] = duplicates;
      }
      keep_clamped(state, clamped);
      Statement up(db_, "UPDATE patients SET clinic_state = ? WHERE id = ?");
      up.bind_all(state.dump(), *id).run();
      json detail = {{"fields", taken}, {"lowered", lowered}, {"raise_pending", raised}};
      if (flag_changed) detail["possible_duplicates"] = duplicates;
      if (name_changed && !name_taken.empty()) detail["pseudonym_taken"] = name_taken;
      if (!clamped.empty()) detail["clamped"] = clamped;
      audit.detail = detail.dump();
      if (!raised.empty() || flag_changed || name_changed) result = ClinicImport::updated;
    }
    receive_stamps(db_, clocks, instance);
    if (result != ClinicImport::unchanged) {
      audit.target = "patient/" + std::to_string(*id);
      insert_audit(audit);
    }
    exec("COMMIT");
    return result;
  } catch (...) {
    rollback();
    throw;
  }
}

std::optional<ClinicRaise> Store::clinic_raise(std::int64_t patient_id) {
  const std::lock_guard lock(mutex_);
  Statement q(db_,
              "SELECT doc, raised, received_at FROM clinic_pending_raises WHERE patient_id = ?");
  if (!q.bind(1, patient_id).step()) return std::nullopt;
  ClinicRaise r;
  detail::read_stored("patient " + std::to_string(patient_id) + "'s clinic raise", [&] {
    const json doc = json::parse(q.text(0));
    json full = patient_doc_of({{"pseudonym", ""},
                                {"affected_side", "unknown"},
                                {"rom_limits_deg", doc.at("rom_limits_deg")},
                                {"force_limit_n", doc.at("force_limit_n")}},
                               "");
    const Patient p = detail::read_patient(patient_id, full.dump());
    r.rom = p.rom;
    r.force_limit_n = p.force_limit_n;
    r.raised = json::parse(q.text(1)).get<std::vector<std::string>>();
  });
  r.received_at = q.real(2);
  return r;
}

std::optional<Patient> Store::confirm_clinic_raise(std::int64_t patient_id,
                                                   const std::string& username) {
  const std::lock_guard lock(mutex_);
  std::string raise_text, raised_text, limits_hlc, doc_text, state_text;
  {
    Statement q(db_,
                "SELECT r.doc, r.raised, r.limits_hlc, p.doc, coalesce(p.clinic_state, '{}') FROM "
                "clinic_pending_raises AS r JOIN patients AS p ON p.id = r.patient_id "
                "WHERE r.patient_id = ?");
    if (!q.bind(1, patient_id).step()) return std::nullopt;
    q.columns(raise_text, raised_text, limits_hlc, doc_text, state_text);
  }
  exec("BEGIN IMMEDIATE");
  try {
    json doc, state;
    Patient out;
    detail::read_stored("patient " + std::to_string(patient_id), [&] {
      const json raise = json::parse(raise_text);
      doc = json::parse(doc_text);
      state = json::parse(state_text);
      for (const char* key : {"rom_limits_deg", "force_limit_n"}) {
        doc[key] = raise.at(key);
        state["fields"][key] = raise.at(key);
      }
      state["limits_hlc"] = json::parse(limits_hlc);
      out = detail::read_patient(patient_id, doc.dump());
    });
    Statement up(db_, "UPDATE patients SET doc = ?, clinic_state = ? WHERE id = ?");
    up.bind_all(doc.dump(), state.dump(), patient_id).run();
    LimitOrigin origin;
    origin.username = username;
    origin.source = "clinic";
    origin.raised = json::parse(raised_text).get<std::vector<std::string>>();
    detail::insert_limit_change(db_, out, origin);
    Statement del(db_, "DELETE FROM clinic_pending_raises WHERE patient_id = ?");
    del.bind(1, patient_id).run();
    exec("COMMIT");
    return out;
  } catch (...) {
    rollback();
    throw;
  }
}

}  // namespace ankle::store
