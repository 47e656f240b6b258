// The DDS codec (server/dds/src/codec.hpp) without a participant: the IDL types to JSON from
// their one field list (the subscriber's, i.e. ankle-dds-logger's, output), NaN as null, the
// topic names any DDS vendor accepts, and each type through Fast DDS's own CDR serialisation
// and back.
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <cmath>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "codec.hpp"
#include "sample_json.hpp"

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
  EXPECT_EQ(names.size(), 14u);  // every topic of codec.hpp's for_each_topic
}

TEST(DdsCodec, AnOutboxRecordCarriesItsSampleAndAnAcknowledgementItsSequences) {
  ankle_rehab::SessionSummary summary;
  summary.device_id("ankle-1");
  summary.session_id(3);
  ankle_rehab::OutboxRecord record;
  record.device_id("ankle-1");
  record.store_instance("0b9e2c8e-8d8f-4b8a-9a55-0e2f3c1d4b5a");
  record.seq(17);
  record.topic("ankle_rehab_SessionSummary");
  record.sample_json(sample_json(summary));
  const nlohmann::json r = nlohmann::json::parse(sample_json(record));
  EXPECT_EQ(r["seq"], 17);
  EXPECT_EQ(r["store_instance"], "0b9e2c8e-8d8f-4b8a-9a55-0e2f3c1d4b5a");
  // The record inside is its topic's own JSON, as a subscriber of that topic gets it.
  EXPECT_EQ(nlohmann::json::parse(r["sample_json"].get<std::string>())["session_id"], 3);
  ankle_rehab::OutboxAck ack;
  ack.device_id("ankle-1");
  ack.seqs({4, 5, 17});
  EXPECT_EQ(nlohmann::json::parse(sample_json(ack))["seqs"], nlohmann::json::array({4, 5, 17}));
}

TEST(DdsCodec, AClinicPatientIsKeyedByItsClinicIdAndCarriesItsRecord) {
  ankle_rehab::ClinicPatient p;
  p.origin_instance("0b9e2c8e-8d8f-4b8a-9a55-0e2f3c1d4b5a");
  p.local_id(12);
  p.pseudonym("P-12");
  p.record_json(R"({"fields":{"pseudonym":"P-12"},"clocks":{}})");
  const nlohmann::json j = nlohmann::json::parse(sample_json(p));
  EXPECT_EQ(j["origin_instance"], "0b9e2c8e-8d8f-4b8a-9a55-0e2f3c1d4b5a");
  EXPECT_EQ(j["local_id"], 12);
  EXPECT_EQ(j["pseudonym"], "P-12");
  EXPECT_EQ(nlohmann::json::parse(j["record_json"].get<std::string>())["fields"]["pseudonym"],
            "P-12");
}

TEST(DdsCodec, ASampleBecomesJsonWithEveryFieldByItsIdlName) {
  ankle_rehab::SessionSummary m;
  m.device_id("ankle-1");
  m.session_id(42);
  m.patient_pseudonym("P-7");
  m.outcome("completed");
  m.amplitude_deg(12.5);
  m.repetitions(3);
  m.started_by("kim");
  m.mean_sparc(std::nan(""));  // not computed: NaN on the wire, null in the JSON
  const nlohmann::json out = nlohmann::json::parse(sample_json(m));
  EXPECT_EQ(out.at("device_id"), "ankle-1");
  EXPECT_EQ(out.at("session_id"), 42);
  EXPECT_EQ(out.at("patient_pseudonym"), "P-7");
  EXPECT_EQ(out.at("outcome"), "completed");
  EXPECT_EQ(out.at("amplitude_deg"), 12.5);
  EXPECT_EQ(out.at("repetitions"), 3);
  EXPECT_EQ(out.at("started_by"), "kim");
  EXPECT_EQ(out.at("mean_sparc"), nullptr);
  EXPECT_EQ(out.at("ramp_s"), 0.0);  // every field of the type, set or not
  EXPECT_EQ(out.size(), 27u);
}

TEST(DdsCodec, TelemetryBatchesKeepTheirSamplesAndNanAxes) {
  ankle_rehab::TelemetrySample sample;
  sample.t_s(1.25);
  sample.sample_unix_s(1.7e9);
  sample.measured_pose_deg({1.0, std::nan(""), -2.0});
  sample.force_n({10.0, 20.0, 30.0});
  ankle_rehab::Telemetry m;
  m.device_id("ankle-1");
  m.session_id(5);
  m.batch_seq(9);
  m.state("running");
  m.samples({sample, sample});
  const nlohmann::json out = nlohmann::json::parse(sample_json(m));
  ASSERT_EQ(out.at("samples").size(), 2u);
  EXPECT_EQ(out.at("samples")[1].at("t_s"), 1.25);
  EXPECT_EQ(out.at("samples")[0].at("measured_pose_deg"), nlohmann::json({1.0, nullptr, -2.0}));
  EXPECT_EQ(out.at("samples")[0].at("force_n")[2], 30.0);
  EXPECT_EQ(out.at("batch_seq"), 9);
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
  r.device_id("ankle-1");
  r.session_id(3);
  r.index(2);
  r.rom_positive_deg(14.9);
  r.sparc({-1.5, -1.6});
  r.started_by("kim");
  const auto r2 =
      through_cdr<ankle_rehab::RepetitionReport, ankle_rehab::RepetitionReportPubSubType>(r);
  EXPECT_EQ(sample_json(r2), sample_json(r));

  ankle_rehab::DeviceState d;
  d.device_id("ankle-1");
  d.state("aborted");
  d.faults({"estop", "strap_opened"});
  d.pose_deg({1.0, 2.0, 3.0});
  const auto d2 = through_cdr<ankle_rehab::DeviceState, ankle_rehab::DeviceStatePubSubType>(d);
  EXPECT_EQ(sample_json(d2), sample_json(d));
  EXPECT_EQ(d2.faults().size(), 2u);

  ankle_rehab::Heartbeat h;
  h.device_id("ankle-1");
  h.seq(77);
  h.loop_live(true);
  const auto h2 = through_cdr<ankle_rehab::Heartbeat, ankle_rehab::HeartbeatPubSubType>(h);
  EXPECT_EQ(h2.seq(), 77u);
  EXPECT_TRUE(h2.loop_live());
}

}  // namespace
}  // namespace ankle::dds
