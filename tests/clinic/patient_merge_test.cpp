// The clinic's rule for a patient changed on several robots (ankle/clinic/patient_merge.hpp):
// limits the more restrictive when changed apart, as changed when changed on the merged ones;
// any other field the last writer's by the clinic's clock.
#include "ankle/clinic/patient_merge.hpp"

#include <gtest/gtest.h>

namespace ankle::clinic {
namespace {

using nlohmann::json;

const std::string kA = "aaaaaaaa-0000-4000-8000-000000000000";
const std::string kB = "bbbbbbbb-0000-4000-8000-000000000000";

json stamp(std::int64_t ms, std::int64_t counter, const std::string& instance) {
  return {{"physical_ms", ms}, {"counter", counter}, {"instance", instance}};
}

json limits(double plantarflexion, double dorsiflexion) {
  return {{"plantarflexion", plantarflexion},
          {"dorsiflexion", dorsiflexion},
          {"inversion", 20.0},
          {"eversion", 10.0},
          {"adduction", 15.0},
          {"abduction", 15.0}};
}

json change(json hlc, json base, json changed, double pf, double df, double force,
            const std::string& side = "left") {
  return {{"clinic_id", {{"origin_instance", kA}, {"local_id", 1}}},
          {"pseudonym", "P-1"},
          {"affected_side", side},
          {"goals", json::array()},
          {"rom_limits_deg", limits(pf, df)},
          {"force_limit_n", force},
          {"hlc", std::move(hlc)},
          {"limits_base_hlc", std::move(base)},
          {"changed", std::move(changed)},
          {"changed_by", "thera"}};
}

const json kAll = {"pseudonym", "affected_side", "goals", "limits"};

ClinicPatient created() {
  return merge_patient_change(std::nullopt,
                              change(stamp(1000, 0, kA), nullptr, kAll, 30.0, 15.0, 400.0))
      .merged;
}

TEST(PatientMerge, TheFirstChangeMakesThePatient) {
  const ClinicPatient p = created();
  EXPECT_EQ(p.fields["pseudonym"], "P-1");
  EXPECT_EQ(p.fields["rom_limits_deg"]["plantarflexion"], 30.0);
  EXPECT_EQ(p.clocks["limits"], stamp(1000, 0, kA));
}

TEST(PatientMerge, ARaiseMadeOnTheMergedLimitsApplies) {
  const MergeOutcome m = merge_patient_change(
      created(), change(stamp(2000, 0, kA), stamp(1000, 0, kA), {"limits"}, 40.0, 15.0, 450.0));
  EXPECT_EQ(m.outcome["limits"], "applied");
  EXPECT_EQ(m.merged.fields["rom_limits_deg"]["plantarflexion"], 40.0);
  EXPECT_EQ(m.merged.fields["force_limit_n"], 450.0);
}

TEST(PatientMerge, ChangesMadeApartKeepTheMoreRestrictiveOfEachLimit) {
  // A lowers plantarflexion and raises dorsiflexion; B, apart (it replaced the same creation
  // stamp A did, which A's change already moved on from), raises plantarflexion, lowers force.
  const ClinicPatient after_a =
      merge_patient_change(
          created(), change(stamp(2000, 0, kA), stamp(1000, 0, kA), {"limits"}, 25.0, 20.0, 400.0))
          .merged;
  const MergeOutcome m = merge_patient_change(
      after_a, change(stamp(2500, 0, kB), stamp(1000, 0, kA), {"limits"}, 35.0, 15.0, 300.0));
  EXPECT_EQ(m.outcome["limits"], "merged");
  EXPECT_EQ(m.merged.fields["rom_limits_deg"]["plantarflexion"], 25.0);  // A's, stricter
  EXPECT_EQ(m.merged.fields["rom_limits_deg"]["dorsiflexion"], 15.0);    // B's, stricter
  EXPECT_EQ(m.merged.fields["force_limit_n"], 300.0);                    // B's, stricter
  EXPECT_EQ(m.outcome["stricter_kept"], json({"plantarflexion"}));
  // The merge is no robot's limits: a later raise by B on its own (unmerged) limits merges
  // again rather than apply.
  EXPECT_EQ(m.merged.clocks["limits"]["merged"], true);
  const MergeOutcome again = merge_patient_change(
      m.merged, change(stamp(3000, 0, kB), stamp(2500, 0, kB), {"limits"}, 50.0, 15.0, 300.0));
  EXPECT_EQ(again.outcome["limits"], "merged");
  EXPECT_EQ(again.merged.fields["rom_limits_deg"]["plantarflexion"], 25.0);
  // B with the merged limits in view (imported): its raise applies.
  const MergeOutcome seen = merge_patient_change(
      again.merged,
      change(stamp(4000, 0, kB), again.merged.clocks["limits"], {"limits"}, 28.0, 15.0, 300.0));
  EXPECT_EQ(seen.outcome["limits"], "applied");
  EXPECT_EQ(seen.merged.fields["rom_limits_deg"]["plantarflexion"], 28.0);
}

TEST(PatientMerge, OtherFieldsAreTheLastWritersByStampWhateverTheArrival) {
  const ClinicPatient p = created();
  // B's side change is later by the clock but arrives first; A's earlier one arrives after.
  const MergeOutcome b = merge_patient_change(
      p, change(stamp(3000, 0, kB), nullptr, {"affected_side"}, 30.0, 15.0, 400.0, "right"));
  EXPECT_EQ(b.outcome["applied"], json({"affected_side"}));
  const MergeOutcome a = merge_patient_change(
      b.merged, change(stamp(2000, 5, kA), nullptr, {"affected_side"}, 30.0, 15.0, 400.0, "left"));
  EXPECT_EQ(a.outcome["kept"], json({"affected_side"}));
  EXPECT_EQ(a.merged.fields["affected_side"], "right");
  // The same time and counter: the instance decides (B's UUID sorts after A's).
  const MergeOutcome tie = merge_patient_change(
      a.merged, change(stamp(3000, 0, kA), nullptr, {"affected_side"}, 30.0, 15.0, 400.0, "left"));
  EXPECT_EQ(tie.merged.fields["affected_side"], "right");
  // A field the change did not change stays as it was.
  EXPECT_EQ(tie.merged.fields["rom_limits_deg"]["plantarflexion"], 30.0);
  EXPECT_EQ(tie.outcome["limits"], "unchanged");
}

TEST(PatientMerge, TheSamePersonOnTwoRobotsIsOnePatientWithTheStricterLimits) {
  // A registered P-1 at 1000 (plantarflexion 30, dorsiflexion 15, force 400, left); B, apart,
  // at 1500 with plantarflexion 20, dorsiflexion 25, force 350 and the right side.
  const ClinicPatient a = created();
  const ClinicPatient b =
      merge_patient_change(std::nullopt,
                           change(stamp(1500, 0, kB), nullptr, kAll, 20.0, 25.0, 350.0, "right"))
          .merged;
  const MergeOutcome m = merge_same_person(a, b);
  EXPECT_EQ(m.merged.fields["rom_limits_deg"]["plantarflexion"], 20.0);  // B's, stricter
  EXPECT_EQ(m.merged.fields["rom_limits_deg"]["dorsiflexion"], 15.0);    // A's, stricter
  EXPECT_EQ(m.merged.fields["force_limit_n"], 350.0);
  EXPECT_EQ(m.outcome["stricter_kept"], json({"dorsiflexion"}));
  EXPECT_EQ(m.outcome["stricter_taken"], json({"plantarflexion", "force_limit_n"}));
  // The side is B's, the later writer's; the stamps go with the fields.
  EXPECT_EQ(m.merged.fields["affected_side"], "right");
  EXPECT_EQ(m.merged.clocks["affected_side"], stamp(1500, 0, kB));
  // The limits are no robot's: either robot's next change of them merges again.
  EXPECT_EQ(m.merged.clocks["limits"]["merged"], true);
  EXPECT_EQ(m.merged.clocks["limits"]["physical_ms"], 1500);
  const MergeOutcome raise = merge_patient_change(
      m.merged, change(stamp(2000, 0, kA), stamp(1000, 0, kA), {"limits"}, 40.0, 30.0, 500.0));
  EXPECT_EQ(raise.outcome["limits"], "merged");
  EXPECT_EQ(raise.merged.fields["rom_limits_deg"]["plantarflexion"], 20.0);
  // Whichever is kept, the same patient comes out.
  const MergeOutcome other_way = merge_same_person(b, a);
  EXPECT_EQ(other_way.merged.fields, m.merged.fields);
  EXPECT_EQ(other_way.merged.clocks, m.merged.clocks);
}

}  // namespace
}  // namespace ankle::clinic
