// The clinic's merge of a patient's changes (patient_merge.hpp).
#include "ankle/clinic/patient_merge.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "ankle/core/hlc.hpp"

namespace ankle::clinic {

using nlohmann::json;

namespace {

core::Hlc hlc_of(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("a patient change without its clock stamp");
  return {j.at("physical_ms").get<std::int64_t>(), j.at("counter").get<std::int64_t>(),
          j.at("instance").get<std::string>()};
}

bool names(const json& changed, const char* field) {
  return std::find(changed.begin(), changed.end(), field) != changed.end();
}

/// The limit-by-limit more restrictive of `a` and `b` (each a magnitude: smaller is stricter);
/// the names where `a`'s value stayed below `b`'s go to `stricter_kept`, those where `b`'s was
/// below to `stricter_taken` (when given).
void narrow(json& stored, const json& received, json& stricter_kept,
            json* stricter_taken = nullptr) {
  const auto narrow_one = [&](json& s, const json& r, const std::string& name) {
    if (s.get<double>() < r.get<double>()) {
      stricter_kept.push_back(name);
    } else {
      if (stricter_taken != nullptr && r.get<double>() < s.get<double>())
        stricter_taken->push_back(name);
      s = r;
    }
  };
  for (auto& [direction, value] : stored["rom_limits_deg"].items())
    narrow_one(value, received.at("rom_limits_deg").at(direction), direction);
  narrow_one(stored["force_limit_n"], received.at("force_limit_n"), "force_limit_n");
}

}  // namespace

MergeOutcome merge_patient_change(const std::optional<ClinicPatient>& current, const json& change) {
  const json& changed = change.at("changed");
  const json& stamp = change.at("hlc");
  const core::Hlc at = hlc_of(stamp);
  MergeOutcome out{current.value_or(ClinicPatient{json::object(), json::object()}),
                   {{"applied", json::array()},
                    {"kept", json::array()},
                    {"limits", "unchanged"},
                    {"stricter_kept", json::array()}}};
  json& fields = out.merged.fields;
  json& clocks = out.merged.clocks;

  for (const char* field : {"pseudonym", "affected_side", "goals"}) {
    if (!names(changed, field)) continue;
    if (!clocks.contains(field) || hlc_of(clocks[field]) < at) {
      fields[field] = change.at(field);
      clocks[field] = stamp;
      out.outcome["applied"].push_back(field);
    } else {
      out.outcome["kept"].push_back(field);
    }
  }

  if (names(changed, "limits")) {
    const json& replaced = change.at("limits_base_hlc");
    if (!clocks.contains("limits") || replaced == clocks["limits"]) {
      fields["rom_limits_deg"] = change.at("rom_limits_deg");
      fields["force_limit_n"] = change.at("force_limit_n");
      clocks["limits"] = stamp;
      out.outcome["limits"] = "applied";
    } else {
      narrow(fields, change, out.outcome["stricter_kept"]);
      json merged = std::max(hlc_of(clocks["limits"]), at) == at ? stamp : clocks["limits"];
      merged["merged"] = true;
      clocks["limits"] = std::move(merged);
      out.outcome["limits"] = "merged";
    }
  }
  if (!fields.contains("pseudonym") || !fields.contains("rom_limits_deg"))
    throw std::invalid_argument("the first change of a clinic patient names every field");
  return out;
}

MergeOutcome merge_same_person(const ClinicPatient& kept, const ClinicPatient& other) {
  MergeOutcome out{kept,
                   {{"fields", json::array()},
                    {"stricter_kept", json::array()},
                    {"stricter_taken", json::array()}}};
  json& fields = out.merged.fields;
  json& clocks = out.merged.clocks;
  for (const char* field : {"pseudonym", "affected_side", "goals"}) {
    if (!other.clocks.contains(field)) continue;
    if (!clocks.contains(field) || hlc_of(clocks[field]) < hlc_of(other.clocks.at(field))) {
      fields[field] = other.fields.at(field);
      clocks[field] = other.clocks.at(field);
      out.outcome["fields"].push_back(field);
    }
  }
  narrow(fields, other.fields, out.outcome["stricter_kept"], &out.outcome["stricter_taken"]);
  const json& theirs = other.clocks.at("limits");
  json merged = hlc_of(clocks.at("limits")) < hlc_of(theirs) ? theirs : clocks.at("limits");
  merged["merged"] = true;
  clocks["limits"] = std::move(merged);
  return out;
}

}  // namespace ankle::clinic
