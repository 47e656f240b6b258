// The DDS codec (server/dds/src/codec.hpp) without a participant: JSON <-> the IDL types in both
// directions from one field list, NaN as null, absent fields keeping their defaults, wrong types
// refused, the topic names any DDS vendor accepts, and each type through Fast DDS's own CDR
// serialisation and back.
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <cmath>
#include <set>
#include <string>

#include "codec.hpp"

namespace ankle::dds {
namespace {

TEST(DdsCodec, TopicNamesAreValidForEveryVendorAndUnique) {
  std::set<std::string> names;
  for_each_topic([&]<class T, class P>(const char* name) {
    const std::string n(name);
    EXPECT_EQ(n.rfind("ankle_rehab_", 0), 0u) << n;
    // The DDS grammar allows letters, digits and '_' (Cyclone refuses a '.').
    for (const char c : n)
      EXPECT_TRUE(std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_') << n;
    EXPECT_TRUE(names.insert(n).second) << "twice: " << n;
    P type;
    EXPECT_EQ(std::string(type.getName()).rfind("ankle_rehab::", 0), 0u) << type.getName();
  });
  EXPECT_EQ(names.size(), 9u);
}

TEST(DdsCodec, ASessionSummaryRoundTripsThroughJson) {
  const nlohmann::json in = {
      {"device_id", "ankle-1"},  {"session_id", 42},           {"patient_pseudonym", "P-7"},
      {"outcome", "completed"},  {"amplitude_deg", 12.5},      {"repetitions", 3},
      {"started_unix_s", 1.7e9}, {"ended_unix_s", 1.7e9 + 90}, {"started_by", "kim"},
      {"mean_sparc", nullptr}};  // not computed: NaN on the wire
  ankle_rehab::SessionSummary m;
  from_json(in, m);
  EXPECT_EQ(m.device_id(), "ankle-1");
  EXPECT_EQ(m.session_id(), 42);
  EXPECT_EQ(m.repetitions(), 3);
  EXPECT_DOUBLE_EQ(m.amplitude_deg(), 12.5);
  EXPECT_TRUE(std::isnan(m.mean_sparc()));
  EXPECT_DOUBLE_EQ(m.hold_s(), 0.0);  // absent: the IDL default
  const nlohmann::json out = to_json(m);
  for (const auto& [k, v] : in.items()) {
    if (!v.is_null()) {
      EXPECT_EQ(out.at(k), v) << k;
    }
  }
  EXPECT_TRUE(out.contains("ramp_s"));  // every field of the type, present or not in the input
}

TEST(DdsCodec, TelemetryBatchesKeepTheirSamplesAndNanAxes) {
  nlohmann::json sample = {{"t_s", 1.25},
                           {"sample_unix_s", 1.7e9},
                           {"measured_pose_deg", {1.0, nullptr, -2.0}},
                           {"force_n", {10.0, 20.0, 30.0}}};
  const nlohmann::json in = {{"device_id", "ankle-1"},
                             {"session_id", 5},
                             {"batch_seq", 9},
                             {"state", "running"},
                             {"samples", {sample, sample}}};
  ankle_rehab::Telemetry m;
  from_json(in, m);
  ASSERT_EQ(m.samples().size(), 2u);
  EXPECT_DOUBLE_EQ(m.samples()[1].t_s(), 1.25);
  EXPECT_TRUE(std::isnan(m.samples()[0].measured_pose_deg()[1]));
  EXPECT_DOUBLE_EQ(m.samples()[0].force_n()[2], 30.0);
  const nlohmann::json out = to_json(m);
  EXPECT_EQ(out.at("samples").size(), 2u);
  EXPECT_EQ(out.at("batch_seq"), 9);
}

TEST(DdsCodec, AFieldOfTheWrongTypeIsRefused) {
  ankle_rehab::SessionState m;
  EXPECT_THROW(from_json({{"session_id", "forty-two"}}, m), nlohmann::json::exception);
  EXPECT_THROW(from_json({{"state", 3}}, m), nlohmann::json::exception);
  ankle_rehab::SafetyEvent e;
  from_json({{"kind", "estop"}, {"leg", nullptr}}, e);  // no single leg: 0
  EXPECT_EQ(e.leg(), 0);
}

/// Serialises `m` with its generated PubSubType and reads it back.
template <class T, class P>
T through_cdr(T& m) {
  P type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&m)());
  EXPECT_TRUE(type.serialize(&m, &payload));
  T back;
  EXPECT_TRUE(type.deserialize(&payload, &back));
  return back;
}

TEST(DdsCodec, EveryTopicsTypeSurvivesCdrWithTheValuesTheDaemonSends) {
  ankle_rehab::RepetitionReport r;
  from_json({{"device_id", "ankle-1"},
             {"session_id", 3},
             {"index", 2},
             {"rom_positive_deg", 14.9},
             {"sparc", {-1.5, -1.6}},
             {"started_by", "kim"}},
            r);
  const auto r2 =
      through_cdr<ankle_rehab::RepetitionReport, ankle_rehab::RepetitionReportPubSubType>(r);
  EXPECT_EQ(to_json(r2), to_json(r));

  ankle_rehab::DeviceState d;
  from_json({{"device_id", "ankle-1"},
             {"state", "aborted"},
             {"faults", {"estop", "strap_opened"}},
             {"pose_deg", {1.0, 2.0, 3.0}}},
            d);
  const auto d2 = through_cdr<ankle_rehab::DeviceState, ankle_rehab::DeviceStatePubSubType>(d);
  EXPECT_EQ(to_json(d2), to_json(d));
  EXPECT_EQ(d2.faults().size(), 2u);

  ankle_rehab::Heartbeat h;
  from_json({{"device_id", "ankle-1"}, {"seq", 77}, {"loop_live", true}}, h);
  const auto h2 = through_cdr<ankle_rehab::Heartbeat, ankle_rehab::HeartbeatPubSubType>(h);
  EXPECT_EQ(h2.seq(), 77u);
  EXPECT_TRUE(h2.loop_live());
}

}  // namespace
}  // namespace ankle::dds
