// The FHIR export (server/json/src/fhir.cpp) of a patient with a session of every kind: each
// session is one Procedure with its kind's own words. The procedures' words were a table of the
// first four kinds, so a patient with an isotonic, assist-as-needed or active range session could
// not be exported at all (std::out_of_range from the whole export, on the robot and the clinic).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "ankle/json/fhir.hpp"

namespace ankle::json {
namespace {

TEST(FhirKinds, APatientWithASessionOfEveryKindIsExportedOneProcedureEach) {
  FhirExport e;
  e.patient.id = 1;
  e.patient.pseudonym = "P-KINDS";
  e.device_id = "ward-1";
  e.devices = {{"ward-1", "test"}};
  e.exported_at = 1.7e9;
  for (std::size_t k = 0; k < store::kSessionKindNames.size(); ++k) {
    store::Session s;
    s.id = static_cast<std::int64_t>(k) + 1;
    s.patient_id = 1;
    s.kind = static_cast<store::SessionKind>(k);
    s.state = store::SessionState::completed;
    if (store::is_active(s.kind)) {
      core::ActiveSpec spec;
      spec.kind = static_cast<core::ActiveKind>(
          k - static_cast<std::size_t>(store::SessionKind::isometric));
      s.active = spec;
      core::ActiveResult r;
      r.sign = 1;
      r.peak_nm = 12.5;
      s.active_results.push_back(r);
    }
    e.sessions.push_back(s);
  }
  nlohmann::json bundle;
  ASSERT_NO_THROW(bundle = fhir_bundle(e));
  std::set<std::string> texts;
  int procedures = 0;
  for (const auto& entry : bundle.at("entry")) {
    const auto& r = entry.at("resource");
    if (r.at("resourceType") != "Procedure") continue;
    ++procedures;
    texts.insert(r.at("code").at("text").get<std::string>());
  }
  EXPECT_EQ(procedures, static_cast<int>(store::kSessionKindNames.size()));
  EXPECT_EQ(texts.size(), store::kSessionKindNames.size()) << "each kind in its own words";
}

}  // namespace
}  // namespace ankle::json
