// The clinic's patients come back to the robot (docs/clinic.md, "Patients across robots"):
// limits from another robot (maybe another model, with wider hard limits) are clamped to this
// device's, and said so; the same pseudonym registered on two robots is flagged, and once the
// clinic merged the two the record here becomes the merged patient's, its name and id kept.
#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/store/store.hpp"
#include "store/store_fixture.hpp"

namespace ankle::store {
namespace {

using nlohmann::json;

const std::string kOther = "0b0e5b6c-0000-4000-8000-00000000000b";

/// This device: every ROM limit 30°, force 300 N.
LimitCeiling ceiling() {
  LimitCeiling c;
  for (const core::RomField& f : core::kRomFields)
    c.rom.*f.member = core::deg_to_rad(30.0);
  c.force_limit_n = 300.0;
  return c;
}

json stamp(std::int64_t ms, const std::string& instance) {
  return {{"physical_ms", ms}, {"counter", 0}, {"instance", instance}};
}

/// Another robot's patient as the records service publishes it.
json record(double plantarflexion_deg, double force_n, std::int64_t limits_ms,
            json extra = json::object()) {
  json rom = {{"plantarflexion", plantarflexion_deg},
              {"dorsiflexion", 20.0},
              {"inversion", 20.0},
              {"eversion", 10.0},
              {"adduction", 15.0},
              {"abduction", 15.0}};
  json r = {{"fields",
             {{"pseudonym", "P-WIDE"},
              {"affected_side", "left"},
              {"goals", json::array()},
              {"rom_limits_deg", rom},
              {"force_limit_n", force_n}}},
            {"clocks",
             {{"pseudonym", stamp(1000, kOther)},
              {"affected_side", stamp(1000, kOther)},
              {"goals", stamp(1000, kOther)},
              {"limits", stamp(limits_ms, kOther)}}},
            {"origin_device", "ward-wide"}};
  r.update(extra);
  return r;
}

/// The store's clinic imports in the audit, oldest first.
std::vector<AuditEntry> imports(Store& store) {
  std::vector<AuditEntry> out;
  for (const AuditEntry& e : store.audit(100))
    if (e.action == "patient.clinic_import") out.insert(out.begin(), e);
  return out;
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

TEST_F(StoreTest, ClinicLimitsAboveThisDevicesAreClampedToThemAndSaidSo) {
  // Another model allows plantarflexion 45° and 500 N: this device takes 30° and 300 N.
  ASSERT_EQ(store_->import_clinic_patient(kOther, 4, record(45.0, 500.0, 1000).dump(), ceiling()),
            Store::ClinicImport::created);
  const Patient p = store_->patients().at(0);
  EXPECT_DOUBLE_EQ(core::rad_to_deg(p.rom.plantarflexion_rad), 30.0);
  EXPECT_DOUBLE_EQ(core::rad_to_deg(p.rom.dorsiflexion_rad), 20.0);
  EXPECT_DOUBLE_EQ(p.force_limit_n, 300.0);
  const auto link = store_->clinic_link(p.id);
  ASSERT_TRUE(link);
  EXPECT_EQ(link->from_robot, "ward-wide");
  ASSERT_EQ(link->clamped.size(), 2u);
  EXPECT_EQ(link->clamped[0].limit, "plantarflexion");
  EXPECT_DOUBLE_EQ(link->clamped[0].clinic, 45.0);
  EXPECT_DOUBLE_EQ(link->clamped[0].device, 30.0);
  EXPECT_EQ(link->clamped[1].limit, "force_limit_n");
  const json detail = json::parse(imports(*store_).at(0).detail);
  EXPECT_EQ(detail["clamped"][0]["limit"], "plantarflexion") << detail;
  // Nothing of the clamp goes back out as a change of this robot's.
  EXPECT_EQ(store_->outbox_size(), 0);

  // The clinic lowers them below the ceiling: they apply, and nothing is clamped any more.
  ASSERT_EQ(store_->import_clinic_patient(kOther, 4, record(25.0, 250.0, 2000).dump(), ceiling()),
            Store::ClinicImport::updated);
  const Patient lowered = *store_->patient(p.id);
  EXPECT_DOUBLE_EQ(core::rad_to_deg(lowered.rom.plantarflexion_rad), 25.0);
  EXPECT_DOUBLE_EQ(lowered.force_limit_n, 250.0);
  EXPECT_TRUE(store_->clinic_link(p.id)->clamped.empty());
  // A raise above the ceiling is held at the ceiling, never above it.
  (void)store_->import_clinic_patient(kOther, 4, record(60.0, 250.0, 3000).dump(), ceiling());
  const auto raise = store_->clinic_raise(p.id);
  ASSERT_TRUE(raise);
  EXPECT_DOUBLE_EQ(core::rad_to_deg(raise->rom.plantarflexion_rad), 30.0);
  EXPECT_EQ(store_->clinic_link(p.id)->clamped.at(0).clinic, 60.0);
}

TEST_F(StoreTest, APossibleDuplicateIsFlaggedConfirmedAndOnceMergedTheRecordIsTheKeptOnes) {
  Patient mine;
  mine.pseudonym = "P-WIDE";
  mine.display_name = "Ada Here";
  mine.rom = ceiling().rom;
  mine.force_limit_n = 200.0;
  LimitOrigin created;
  created.username = "thera";
  created.source = "created";
  const Patient p = store_->add_patient(mine, created);
  const std::string instance = store_->instance_uuid();
  const json me = {{"origin_instance", instance}, {"local_id", p.id}};
  const json other = {{"origin_instance", kOther}, {"local_id", 4}, {"robot", "ward-wide"}};
  // The other robot's patient of this pseudonym: not imported here, and this one not flagged
  // by it; this one's own record from the clinic names it.
  EXPECT_EQ(
      store_->import_clinic_patient(
          kOther, 4, record(20.0, 250.0, 1000, {{"possible_duplicates", json::array({me})}}).dump(),
          ceiling()),
      Store::ClinicImport::pseudonym_taken);
  EXPECT_TRUE(store_->clinic_link(p.id)->possible_duplicates.empty());
  ClinicPatientRef ref{kOther, 4, ""};
  EXPECT_FALSE(store_->confirm_same_person(p.id, ref, "thera"));
  const json own_fields = {{"pseudonym", "P-WIDE"},
                           {"affected_side", "unknown"},
                           {"goals", json::array()},
                           {"rom_limits_deg", record(30.0, 0, 0)["fields"]["rom_limits_deg"]},
                           {"force_limit_n", 200.0}};
  json own = record(30.0, 200.0, 500, {{"possible_duplicates", json::array({other})}});
  own["fields"] = own_fields;
  (void)store_->import_clinic_patient(instance, p.id, own.dump(), ceiling());
  ASSERT_EQ(store_->clinic_link(p.id)->possible_duplicates.size(), 1u);
  EXPECT_EQ(store_->clinic_link(p.id)->possible_duplicates[0].robot, "ward-wide");

  // Confirmed here: it leaves in the outbox, naming both clinic ids.
  const auto before = store_->outbox_size();
  ASSERT_TRUE(store_->confirm_same_person(p.id, ref, "thera"));
  EXPECT_EQ(store_->outbox_size(), before + 1);
  const OutboxEntry sent = store_->outbox_pending(0, 100).back();
  EXPECT_EQ(sent.topic, "clinic_patient_same_person");
  const json confirmation = json::parse(sent.sample);
  EXPECT_EQ(confirmation["clinic_id"], me);
  EXPECT_EQ(confirmation["other"], (json{{"origin_instance", kOther}, {"local_id", 4}}));
  EXPECT_EQ(confirmation["changed_by"], "thera");
  EXPECT_EQ(store_->clinic_link(p.id)->same_person_confirmed->local_id, 4);

  // The clinic kept the other and merged this one into it: this record becomes the kept one's
  // (merged_from names it), with the merged (stricter) limits, its id and name kept.
  // Its limits' stamp is the later of the two (merge_same_person): after this robot's own.
  json merged =
      record(20.0, 200.0, now_ms() + 60'000,
             {{"merged_from",
               json::array(
                   {json{{"origin_instance", instance}, {"local_id", p.id}, {"robot", "here"}}})}});
  ASSERT_EQ(store_->import_clinic_patient(kOther, 4, merged.dump(), ceiling()),
            Store::ClinicImport::updated);
  ASSERT_EQ(store_->patients().size(), 1u);
  const Patient after = *store_->patient(p.id);
  EXPECT_EQ(after.display_name, "Ada Here");
  EXPECT_DOUBLE_EQ(core::rad_to_deg(after.rom.plantarflexion_rad), 20.0);
  const auto link = store_->clinic_link(p.id);
  EXPECT_TRUE(link->possible_duplicates.empty());
  EXPECT_FALSE(link->same_person_confirmed);
  EXPECT_EQ(link->from_robot, "");  // registered here
  // This robot's next change is the kept patient's.
  Patient changed = after;
  changed.rom.eversion_rad = core::deg_to_rad(7.0);
  (void)store_->update_patient(p.id, changed, created);
  const json last = json::parse(store_->outbox_pending(0, 100).back().sample);
  EXPECT_EQ(last["clinic_id"], (json{{"origin_instance", kOther}, {"local_id", 4}}));
  // Its own old clinic id, published as merged into the other, changes nothing here.
  EXPECT_EQ(store_->import_clinic_patient(
                instance, p.id,
                record(30.0, 200.0, 500,
                       {{"merged_into", json{{"origin_instance", kOther}, {"local_id", 4}}}})
                    .dump(),
                ceiling()),
            Store::ClinicImport::unchanged);
  EXPECT_EQ(store_->patients().size(), 1u);
}

// The clinic renames a patient from another robot to a pseudonym a patient of this robot has:
// the imported one keeps its pseudonym here, said so in its clinic link and the audit, and takes
// the clinic's once this robot's own patient has been renamed.
TEST_F(StoreTest, ARenameToAPseudonymTakenHereKeepsTheOldOneAndSaysSo) {
  ASSERT_EQ(store_->import_clinic_patient(kOther, 4, record(20.0, 250.0, 1000).dump(), ceiling()),
            Store::ClinicImport::created);
  const std::int64_t imported = store_->patients().at(0).id;
  Patient mine;
  mine.pseudonym = "P-HERE";
  mine.rom = ceiling().rom;
  mine.force_limit_n = 200.0;
  const Patient here = store_->add_patient(mine);
  json renamed = record(20.0, 250.0, 1000);
  renamed["fields"]["pseudonym"] = "P-HERE";
  renamed["clocks"]["pseudonym"] = stamp(2000, kOther);
  EXPECT_EQ(store_->import_clinic_patient(kOther, 4, renamed.dump(), ceiling()),
            Store::ClinicImport::updated);
  EXPECT_EQ(store_->patient(imported)->pseudonym, "P-WIDE");
  EXPECT_EQ(store_->patient(here.id)->pseudonym, "P-HERE");
  EXPECT_EQ(store_->clinic_link(imported)->pseudonym_taken, "P-HERE");
  EXPECT_EQ(json::parse(imports(*store_).back().detail).value("pseudonym_taken", ""), "P-HERE");
  // The same record again: nothing new to say.
  EXPECT_EQ(store_->import_clinic_patient(kOther, 4, renamed.dump(), ceiling()),
            Store::ClinicImport::unchanged);
  // This robot's patient renamed: the clinic's next record of the other one takes its name.
  Patient moved = *store_->patient(here.id);
  moved.pseudonym = "P-HERE-2";
  ASSERT_TRUE(store_->update_patient(here.id, moved));
  EXPECT_EQ(store_->import_clinic_patient(kOther, 4, renamed.dump(), ceiling()),
            Store::ClinicImport::updated);
  EXPECT_EQ(store_->patient(imported)->pseudonym, "P-HERE");
  EXPECT_EQ(store_->clinic_link(imported)->pseudonym_taken, "");
}

}  // namespace
}  // namespace ankle::store
