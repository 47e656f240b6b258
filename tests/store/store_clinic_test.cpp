// A patient's clinic record leaves the robot (docs/clinic.md, "Patients across robots"): each
// change of the pseudonym, limits, side or goals puts one `clinic_patient_change` record into
// the outbox, stamped by the clinic's clock, naming the patient by clinic id and never by name.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ankle/core/units.hpp"
#include "ankle/store/store.hpp"
#include "store/store_fixture.hpp"

namespace ankle::store {
namespace {

using nlohmann::json;

LimitOrigin by_therapist(const std::string& source) {
  LimitOrigin origin;
  origin.username = "thera";
  origin.source = source;
  return origin;
}

std::vector<json> patient_changes(Store& store) {
  std::vector<json> out;
  for (const OutboxEntry& e : store.outbox_pending(0, 100))
    if (e.topic == "clinic_patient_change") out.push_back(json::parse(e.sample));
  return out;
}

Patient a_patient() {
  Patient p;
  p.pseudonym = "P-CLINIC";
  p.display_name = "Ada Example";
  p.rom.plantarflexion_rad = core::deg_to_rad(30.0);
  p.rom.dorsiflexion_rad = core::deg_to_rad(15.0);
  p.rom.inversion_rad = core::deg_to_rad(20.0);
  p.rom.eversion_rad = core::deg_to_rad(10.0);
  p.rom.adduction_rad = core::deg_to_rad(15.0);
  p.rom.abduction_rad = core::deg_to_rad(15.0);
  p.force_limit_n = 400.0;
  p.affected_side = core::Side::left;
  return p;
}

TEST_F(StoreTest, EachClinicChangeOfAPatientLeavesInTheOutboxWithoutTheName) {
  Patient p = store_->add_patient(a_patient(), by_therapist("created"));
  const std::string instance = store_->instance_uuid();
  // The name alone is no clinic change: nothing more goes out.
  p.display_name = "Ada B. Example";
  (void)store_->update_patient(p.id, p);
  p.rom.plantarflexion_rad = core::deg_to_rad(25.0);
  (void)store_->update_patient(p.id, p, by_therapist("edited"));
  p.affected_side = core::Side::right;
  (void)store_->update_patient(p.id, p);
  Goal g;
  g.patient_id = p.id;
  g.direction = core::Limit::dorsiflexion;
  g.target_deg = 18.0;
  g.due_date = "2027-02-01";
  g.created_by = "thera";
  const Goal added = store_->add_goal(g);
  ASSERT_TRUE(store_->delete_goal(p.id, added.id));

  const std::vector<json> changes = patient_changes(*store_);
  ASSERT_EQ(changes.size(), 5u);
  for (const json& c : changes) {
    EXPECT_EQ(c.dump().find("Ada"), std::string::npos) << c;
    EXPECT_EQ(c["clinic_id"], (json{{"origin_instance", instance}, {"local_id", p.id}}));
    EXPECT_EQ(c["hlc"]["instance"], instance);
  }
  EXPECT_EQ(changes[0]["changed"], json({"pseudonym", "affected_side", "goals", "limits"}));
  EXPECT_TRUE(changes[0]["limits_base_hlc"].is_null());
  EXPECT_EQ(changes[1]["changed"], json({"limits"}));
  EXPECT_EQ(changes[1]["rom_limits_deg"]["plantarflexion"], 25.0);
  EXPECT_EQ(changes[1]["changed_by"], "thera");
  // The limits' change names the limits it replaced as seen: the creation's.
  EXPECT_EQ(changes[1]["limits_base_hlc"], changes[0]["hlc"]);
  EXPECT_EQ(changes[2]["changed"], json({"affected_side"}));
  EXPECT_EQ(changes[2]["affected_side"], "right");
  EXPECT_EQ(changes[2]["limits_base_hlc"], changes[1]["hlc"]);
  EXPECT_EQ(changes[3]["changed"], json({"goals"}));
  EXPECT_EQ(changes[3]["goals"][0]["direction"], "dorsiflexion");
  EXPECT_EQ(changes[3]["goals"][0]["target_deg"], 18.0);
  EXPECT_EQ(changes[4]["goals"], json::array());
  // The stamps only grow, by time, then counter.
  for (std::size_t i = 1; i < changes.size(); ++i) {
    const json &a = changes[i - 1]["hlc"], &b = changes[i]["hlc"];
    EXPECT_TRUE(std::tie(a["physical_ms"], a["counter"]) < std::tie(b["physical_ms"], b["counter"]))
        << a << " " << b;
  }
}

// A record the DDS side could not send (longer than one sample carries) would stay in the
// outbox for ever and hold back every later change of the patient: the goal that would make it
// so is refused in its transaction, nothing of it kept, and a lowered limit still leaves.
TEST_F(StoreTest, AGoalThatWouldMakeThePatientsClinicRecordTooLongIsRefusedAndNothingKept) {
  Patient p = store_->add_patient(a_patient(), by_therapist("created"));
  Goal g;
  g.patient_id = p.id;
  g.direction = core::Limit::dorsiflexion;
  g.target_deg = 18.0;
  g.created_by = "thera";
  g.note = std::string(500, '\x01');  // the API's bound; 3000 bytes once escaped in JSON
  std::size_t added = 0;
  for (; added < 100; ++added) {
    try {
      (void)store_->add_goal(g);
    } catch (const RecordTooLong& e) {
      EXPECT_NE(std::string(e.what()).find("remove goals or shorten their notes"),
                std::string::npos)
          << e.what();
      break;
    }
  }
  ASSERT_LT(added, 100u) << "no goal was refused";
  EXPECT_GT(added, 10u);
  EXPECT_EQ(store_->goals(p.id).size(), added);
  std::vector<json> changes = patient_changes(*store_);
  ASSERT_EQ(changes.size(), added + 1);
  for (const OutboxEntry& e : store_->outbox_pending(0, 1000))
    EXPECT_LE(e.sample.size(), kMaxOutboxSampleBytes);
  p.rom.plantarflexion_rad = core::deg_to_rad(20.0);
  (void)store_->update_patient(p.id, p, by_therapist("edited"));
  changes = patient_changes(*store_);
  EXPECT_EQ(changes.back()["changed"], json({"limits"}));
  EXPECT_EQ(changes.back()["rom_limits_deg"]["plantarflexion"], 20.0);
}

TEST_F(StoreTest, TheClinicClockKeepsGrowingAfterTheDatabaseIsReopened) {
  Patient p = store_->add_patient(a_patient(), by_therapist("created"));
  const json first = patient_changes(*store_).at(0)["hlc"];
  store_ = std::make_unique<Store>(path_);
  p.affected_side = core::Side::right;
  (void)store_->update_patient(p.id, p);
  const json second = patient_changes(*store_).at(1)["hlc"];
  EXPECT_GE(second["physical_ms"].get<std::int64_t>(), first["physical_ms"].get<std::int64_t>());
  EXPECT_TRUE(second["physical_ms"] > first["physical_ms"] || second["counter"] > first["counter"]);
}

}  // namespace
}  // namespace ankle::store
