// The DDS mapping (server/dds/src/idl_mapping.hpp): each typed notification becomes its IDL
// sample field by field, in the IDL's units, with no JSON in between. Every notification is
// filled with values that differ from the IDL defaults, and every field of the sample is
// checked twice: by its expected value, and by a walk over the IDL type's own field list
// (codec.hpp visit()) that fails when any field was left at its default, so a field the
// mapping drops (today's or one added to the IDL later) fails here.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "ankle/core/units.hpp"
#include "idl_mapping.hpp"
#include "sample_json.hpp"

namespace ankle::dds {
namespace {

using core::rad_to_deg;

/// The fields of `mapped` that still hold the default-constructed type's value.
template <class T>
std::vector<std::string> fields_left_default(const T& mapped) {
  const nlohmann::json got = nlohmann::json::parse(sample_json(mapped));
  const nlohmann::json fresh = nlohmann::json::parse(sample_json(T{}));
  std::vector<std::string> left;
  for (const auto& [key, value] : got.items())
    if (value == fresh.at(key)) left.push_back(key);
  return left;
}

session::SessionContext context() {
  return {42, "P-7", "kim", 1.7e9};
}

core::PlanSpec plan() {
  core::PlanSpec p;
  p.motion = core::Motion::inversion_eversion;
  p.profile = core::ProfileKind::sine;
  p.amplitude_rad = 0.2;
  p.amplitude_neg_rad = 0.1;
  p.omega_max_rad_s = 0.3;
  p.ramp_s = 1.5;
  p.cycles = 6;
  p.hold_s = 0.25;
  p.warmup_cycles = 2;
  return p;
}

session::TelemetryNotice telemetry() {
  session::TelemetryNotice n;
  control::TelemetrySample& s = n.sample;
  s.t_s = 12.5;
  s.session_id = 42;
  s.state = control::SessionState::running;
  s.planned_pose_rad = {0.1, 0.2, 0.3};
  s.measured_pose_rad = {0.11, 0.21, std::nan("")};
  s.planned_rate_rad_s = {0.01, 0.02, 0.03};
  s.measured_rate_rad_s = {0.04, 0.05, 0.06};
  s.actual_displacement_m = {0.001, 0.002, 0.003};
  s.commanded_displacement_m = {0.5, 0.5, 0.5};  // not on DDS
  s.force_n = {10.0, 20.0, 30.0};
  s.strap_closed = true;
  s.buckle_powered = true;
  s.latched = true;
  s.latched_hazards = (1U << static_cast<unsigned>(safety::Hazard::estop)) |
                      (1U << static_cast<unsigned>(safety::Hazard::strap_opened));
  n.sample_unix_s = 1.7e9 + 12.5;
  return n;
}

TEST(IdlMapping, ATelemetrySampleInDegreesAndMillimetres) {
  const auto t = telemetry_sample(telemetry());
  EXPECT_DOUBLE_EQ(t.t_s(), 12.5);
  EXPECT_DOUBLE_EQ(t.sample_unix_s(), 1.7e9 + 12.5);
  EXPECT_DOUBLE_EQ(t.planned_pose_deg()[2], rad_to_deg(0.3));
  EXPECT_DOUBLE_EQ(t.measured_pose_deg()[0], rad_to_deg(0.11));
  EXPECT_TRUE(std::isnan(t.measured_pose_deg()[2]));  // unknown stays unknown
  EXPECT_DOUBLE_EQ(t.planned_rate_deg_s()[1], rad_to_deg(0.02));
  EXPECT_DOUBLE_EQ(t.measured_rate_deg_s()[2], rad_to_deg(0.06));
  EXPECT_DOUBLE_EQ(t.displacement_mm()[1], 2.0);
  EXPECT_DOUBLE_EQ(t.force_n()[2], 30.0);
  EXPECT_TRUE(fields_left_default(t).empty());
}

TEST(IdlMapping, TheDeviceStateOfASample) {
  const auto d = device_state(telemetry(), "ankle-1", 1.8e9);
  EXPECT_EQ(d.device_id(), "ankle-1");
  EXPECT_DOUBLE_EQ(d.stamp_unix_s(), 1.8e9);
  EXPECT_EQ(d.state(), "running");
  EXPECT_TRUE(d.latched());
  EXPECT_EQ(d.faults(), (std::vector<std::string>{"strap_opened", "estop"}));  // by hazard number
  EXPECT_TRUE(d.strap_closed());
  EXPECT_TRUE(d.buckle_powered());
  EXPECT_DOUBLE_EQ(d.pose_deg()[1], rad_to_deg(0.21));
  EXPECT_TRUE(fields_left_default(d).empty()) << ::testing::PrintToString(fields_left_default(d));

  // Published again for a change of state, latch, faults, strap or buckle; not for the pose.
  auto moved = telemetry();
  moved.sample.measured_pose_rad[0] = 0.4;
  EXPECT_FALSE(device_state_changed(d, device_state(moved, "ankle-1", 1.9e9)));
  auto opened = telemetry();
  opened.sample.strap_closed = false;
  EXPECT_TRUE(device_state_changed(d, device_state(opened, "ankle-1", 1.9e9)));
  auto cleared = telemetry();
  cleared.sample.latched_hazards = 1U << static_cast<unsigned>(safety::Hazard::estop);
  EXPECT_TRUE(device_state_changed(d, device_state(cleared, "ankle-1", 1.9e9)));
}

TEST(IdlMapping, ASessionState) {
  const session::SessionStateNotice n{42, "P-7", control::SessionState::paused, 3, 6, 61.5};
  const auto s = session_state(n, "ankle-1", 1.8e9);
  EXPECT_EQ(s.device_id(), "ankle-1");
  EXPECT_EQ(s.session_id(), 42);
  EXPECT_EQ(s.patient_pseudonym(), "P-7");
  EXPECT_DOUBLE_EQ(s.stamp_unix_s(), 1.8e9);
  EXPECT_EQ(s.state(), "paused");
  EXPECT_EQ(s.cycle(), 3);
  EXPECT_EQ(s.cycles(), 6);
  EXPECT_DOUBLE_EQ(s.elapsed_s(), 61.5);
  EXPECT_TRUE(fields_left_default(s).empty()) << ::testing::PrintToString(fields_left_default(s));
}

TEST(IdlMapping, ARepetitionWithItsSessionAndPlan) {
  session::RepetitionNotice n;
  n.session = context();
  n.plan = plan();
  session::RepetitionReport& r = n.repetition.report;
  r.index = 2;
  r.warmup = true;
  r.paused = true;
  r.t_start_s = 10.0;
  r.t_end_s = 22.5;
  r.rom_positive_deg = 14.9;
  r.rom_negative_deg = 7.5;
  r.peak_force_n = 80.0;
  r.constant_speed_fraction = 0.6;
  r.fluctuations = 3;
  r.sparc = {-1.5, -1.6};
  r.ldlj = {-6.0, -6.5};
  r.max_tracking_error_mm = 0.4;
  n.repetition.ended_unix_s = 1.7e9 + 22.5;
  const auto m = repetition_report(n, "ankle-1");
  EXPECT_EQ(m.device_id(), "ankle-1");
  EXPECT_EQ(m.session_id(), 42);
  EXPECT_EQ(m.patient_pseudonym(), "P-7");
  EXPECT_EQ(m.index(), 2);
  EXPECT_TRUE(m.warmup());
  EXPECT_TRUE(m.paused());
  EXPECT_DOUBLE_EQ(m.rom_positive_deg(), 14.9);
  EXPECT_DOUBLE_EQ(m.rom_negative_deg(), 7.5);
  EXPECT_DOUBLE_EQ(m.peak_force_n(), 80.0);
  EXPECT_DOUBLE_EQ(m.constant_speed_fraction(), 0.6);
  EXPECT_EQ(m.fluctuations(), 3);
  EXPECT_EQ(m.sparc(), (std::vector<double>{-1.5, -1.6}));
  EXPECT_EQ(m.ldlj(), (std::vector<double>{-6.0, -6.5}));
  EXPECT_DOUBLE_EQ(m.max_tracking_error_mm(), 0.4);
  EXPECT_DOUBLE_EQ(m.duration_s(), 12.5);
  EXPECT_DOUBLE_EQ(m.ended_unix_s(), 1.7e9 + 22.5);
  EXPECT_DOUBLE_EQ(m.session_started_unix_s(), 1.7e9);
  EXPECT_EQ(m.started_by(), "kim");
  EXPECT_EQ(m.profile(), "sine");
  EXPECT_EQ(m.motion(), "inversion_eversion");
  EXPECT_DOUBLE_EQ(m.amplitude_deg(), rad_to_deg(0.2));
  EXPECT_DOUBLE_EQ(m.amplitude_neg_deg(), rad_to_deg(0.1));
  EXPECT_DOUBLE_EQ(m.omega_max_deg_s(), rad_to_deg(0.3));
  EXPECT_TRUE(fields_left_default(m).empty()) << ::testing::PrintToString(fields_left_default(m));

  // A plan without its own negative amplitude moves as far each way.
  n.plan.amplitude_neg_rad.reset();
  EXPECT_DOUBLE_EQ(repetition_report(n, "ankle-1").amplitude_neg_deg(), rad_to_deg(0.2));
}

TEST(IdlMapping, ASessionSummary) {
  session::SummaryNotice n;
  n.session = context();
  n.ended_unix_s = 1.7e9 + 90.0;
  session::SessionSummary& s = n.summary;
  s.outcome = control::SessionState::aborted;
  s.plan = plan();
  s.planned_duration_s = 120.0;
  s.repetitions = 4;
  s.duration_s = 88.0;
  s.rom_positive_deg = 11.0;
  s.rom_negative_deg = 5.0;
  s.peak_force_n = 95.0;
  s.mean_constant_speed_fraction = 0.7;
  s.mean_sparc = -1.55;
  s.fluctuations = 9;
  s.max_tracking_error_mm = 0.8;
  s.safety_events = 1;
  const auto m = session_summary(n, "ankle-1");
  EXPECT_EQ(m.device_id(), "ankle-1");
  EXPECT_EQ(m.session_id(), 42);
  EXPECT_EQ(m.patient_pseudonym(), "P-7");
  EXPECT_EQ(m.outcome(), "aborted");
  EXPECT_EQ(m.profile(), "sine");
  EXPECT_EQ(m.motion(), "inversion_eversion");
  EXPECT_DOUBLE_EQ(m.amplitude_deg(), rad_to_deg(0.2));
  EXPECT_DOUBLE_EQ(m.amplitude_neg_deg(), rad_to_deg(0.1));
  EXPECT_DOUBLE_EQ(m.omega_max_deg_s(), rad_to_deg(0.3));
  EXPECT_EQ(m.cycles_planned(), 6);
  EXPECT_EQ(m.repetitions(), 4);
  EXPECT_DOUBLE_EQ(m.duration_s(), 88.0);
  EXPECT_DOUBLE_EQ(m.rom_positive_deg(), 11.0);
  EXPECT_DOUBLE_EQ(m.rom_negative_deg(), 5.0);
  EXPECT_DOUBLE_EQ(m.peak_force_n(), 95.0);
  EXPECT_DOUBLE_EQ(m.mean_constant_speed_fraction(), 0.7);
  EXPECT_DOUBLE_EQ(m.mean_sparc(), -1.55);
  EXPECT_EQ(m.fluctuations(), 9);
  EXPECT_DOUBLE_EQ(m.max_tracking_error_mm(), 0.8);
  EXPECT_EQ(m.safety_events(), 1);
  EXPECT_DOUBLE_EQ(m.started_unix_s(), 1.7e9);
  EXPECT_DOUBLE_EQ(m.ended_unix_s(), 1.7e9 + 90.0);
  EXPECT_EQ(m.started_by(), "kim");
  EXPECT_DOUBLE_EQ(m.ramp_s(), 1.5);
  EXPECT_DOUBLE_EQ(m.hold_s(), 0.25);
  EXPECT_EQ(m.warmup_cycles(), 2);
  EXPECT_DOUBLE_EQ(m.planned_duration_s(), 120.0);
  EXPECT_TRUE(fields_left_default(m).empty()) << ::testing::PrintToString(fields_left_default(m));

  // Nothing to average: NaN on the wire (null in a logger's JSON).
  n.summary.mean_sparc.reset();
  n.summary.mean_constant_speed_fraction.reset();
  const auto none = session_summary(n, "ankle-1");
  EXPECT_TRUE(std::isnan(none.mean_sparc()));
  EXPECT_TRUE(std::isnan(none.mean_constant_speed_fraction()));
}

TEST(IdlMapping, AnAssessmentWithItsDirections) {
  session::AssessmentNotice n;
  n.session = context();
  n.ended_unix_s = 1.7e9 + 40.0;
  n.elapsed_s = 40.0;
  n.end_reason = "completed";
  n.result.motion = core::Motion::plantarflexion_dorsiflexion;
  n.result.torque_threshold_nm = 4.5;
  n.result.speed_deg_s = 5.0;
  n.result.outcome = store::SessionState::stopped;
  n.result.directions = {{1, 21.5, 4.6, core::AssessmentStop::torque_threshold},
                         {-1, 12.25, 2.0, core::AssessmentStop::range_end}};
  const auto a = assessment(n, "ankle-1");
  EXPECT_EQ(a.device_id(), "ankle-1");
  EXPECT_EQ(a.session_id(), 42);
  EXPECT_EQ(a.patient_pseudonym(), "P-7");
  EXPECT_EQ(a.outcome(), "stopped");
  EXPECT_EQ(a.motion(), "plantarflexion_dorsiflexion");
  EXPECT_DOUBLE_EQ(a.torque_threshold_nm(), 4.5);
  EXPECT_DOUBLE_EQ(a.speed_deg_s(), 5.0);
  ASSERT_EQ(a.directions().size(), 2u);
  EXPECT_EQ(a.directions()[0].direction(), "plantarflexion");
  EXPECT_DOUBLE_EQ(a.directions()[0].reached_deg(), 21.5);
  EXPECT_DOUBLE_EQ(a.directions()[0].resistance_nm(), 4.6);
  EXPECT_EQ(a.directions()[0].stop(), "torque_threshold");
  EXPECT_EQ(a.directions()[1].direction(), "dorsiflexion");
  EXPECT_EQ(a.directions()[1].stop(), "range_end");
  for (const auto& d : a.directions())
    EXPECT_TRUE(fields_left_default(d).empty()) << ::testing::PrintToString(fields_left_default(d));
  EXPECT_DOUBLE_EQ(a.started_unix_s(), 1.7e9);
  EXPECT_DOUBLE_EQ(a.ended_unix_s(), 1.7e9 + 40.0);
  EXPECT_EQ(a.started_by(), "kim");
  EXPECT_TRUE(fields_left_default(a).empty()) << ::testing::PrintToString(fields_left_default(a));
}

TEST(IdlMapping, AnAssessmentsOutboxRecordCarriesItsCurvesByDirection) {
  session::AssessmentNotice n;
  n.session = context();
  n.result.motion = core::Motion::inversion_eversion;
  n.result.directions = {{1, 9.0, 4.6, core::AssessmentStop::torque_threshold}};
  n.result.curves[0] = {{1.0, 0.5}, {9.0, 4.6}};
  const auto a = assessment(n, "ankle-1");
  const auto record = nlohmann::json::parse(assessment_record_json(a, n.result));
  // The sample's every field as its own topic's JSON, and the curves the topic leaves out, named
  // as the sample names the directions (a direction without a curve has none).
  auto without = record;
  without.erase("curves");
  EXPECT_EQ(without, nlohmann::json::parse(sample_json(a)));
  EXPECT_EQ(record["curves"], nlohmann::json::parse(R"({"inversion": [[1.0, 0.5], [9.0, 4.6]]})"));
  EXPECT_EQ(record["directions"][0]["direction"], "inversion");
}

core::ActiveResult stroke(int sign, core::Contraction c, double peak_nm) {
  core::ActiveResult r;
  r.kind = core::ActiveKind::isokinetic;
  r.index = 1;
  r.sign = sign;
  r.contraction = c;
  r.peak_nm = peak_nm;
  r.mean_nm = 8.5;
  r.duration_s = 2.5;
  r.at_device_limit = true;
  r.angle_rad = core::deg_to_rad(4.0);
  r.work_j = 7.25;
  r.mean_power_w = 2.9;
  r.mean_speed_rad_s = core::deg_to_rad(14.8);
  return r;
}

TEST(IdlMapping, AnActiveSessionsStrengthReportWithItsResultsAndSummary) {
  session::ActiveNotice n;
  n.session = context();
  n.ended_unix_s = 1.7e9 + 60.0;
  n.end_reason = "stop";
  n.outcome = control::SessionState::stopped;
  n.mode = core::ActiveKind::isokinetic;
  n.motion = core::Motion::inversion_eversion;
  n.side = core::Side::left;
  n.results = {stroke(1, core::Contraction::concentric, 30.0),
               stroke(-1, core::Contraction::eccentric, 12.0)};
  const auto m = strength_report(n, "ankle-1");
  EXPECT_EQ(m.device_id(), "ankle-1");
  EXPECT_EQ(m.session_id(), 42);
  EXPECT_EQ(m.patient_pseudonym(), "P-7");
  EXPECT_EQ(m.outcome(), "stopped");
  EXPECT_EQ(m.end_reason(), "stop");
  EXPECT_EQ(m.mode(), "isokinetic");
  EXPECT_EQ(m.motion(), "inversion_eversion");
  EXPECT_EQ(m.side(), "left");
  ASSERT_EQ(m.results().size(), 2u);
  const auto& up = m.results()[0];
  EXPECT_EQ(up.index(), 1);
  EXPECT_EQ(up.direction(), "inversion");
  EXPECT_EQ(up.contraction(), "concentric");
  EXPECT_DOUBLE_EQ(up.peak_nm(), 30.0);
  EXPECT_DOUBLE_EQ(up.mean_nm(), 8.5);
  EXPECT_DOUBLE_EQ(up.duration_s(), 2.5);
  EXPECT_TRUE(up.at_device_limit());
  EXPECT_NEAR(up.angle_deg(), 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(up.work_j(), 7.25);
  EXPECT_DOUBLE_EQ(up.mean_power_w(), 2.9);
  EXPECT_NEAR(up.mean_speed_deg_s(), 14.8, 1e-12);
  EXPECT_TRUE(std::isnan(up.time_to_peak_s())) << "not an isokinetic measure";
  EXPECT_TRUE(std::isnan(up.angle_error_deg()));
  EXPECT_EQ(m.results()[1].direction(), "eversion");
  EXPECT_EQ(m.results()[1].contraction(), "eccentric");
  EXPECT_DOUBLE_EQ(m.best_peak_positive_nm(), 30.0);
  EXPECT_DOUBLE_EQ(m.best_peak_negative_nm(), 12.0);
  EXPECT_DOUBLE_EQ(m.work_positive_j(), 7.25);
  EXPECT_DOUBLE_EQ(m.work_negative_j(), 7.25);
  EXPECT_DOUBLE_EQ(m.agonist_antagonist_ratio(), 2.5);
  EXPECT_DOUBLE_EQ(m.started_unix_s(), 1.7e9);
  EXPECT_DOUBLE_EQ(m.ended_unix_s(), 1.7e9 + 60.0);
  EXPECT_EQ(m.started_by(), "kim");
  EXPECT_TRUE(fields_left_default(m).empty()) << ::testing::PrintToString(fields_left_default(m));

  // An isometric session pushed one way only: no ratio, nothing for the other direction, and
  // the isokinetic measures NaN.
  session::ActiveNotice one;
  one.session = context();
  core::ActiveResult held;
  held.sign = -1;
  held.peak_nm = 20.0;
  held.time_to_peak_s = 1.25;
  held.angle_error_rad = core::deg_to_rad(0.2);
  one.results = {held};
  const auto i = strength_report(one, "ankle-1");
  ASSERT_EQ(i.results().size(), 1u);
  EXPECT_EQ(i.results()[0].direction(), "dorsiflexion");
  EXPECT_EQ(i.results()[0].contraction(), "");
  EXPECT_DOUBLE_EQ(i.results()[0].time_to_peak_s(), 1.25);
  EXPECT_NEAR(i.results()[0].angle_error_deg(), 0.2, 1e-12);
  EXPECT_TRUE(std::isnan(i.results()[0].work_j()));
  EXPECT_TRUE(std::isnan(i.best_peak_positive_nm()));
  EXPECT_DOUBLE_EQ(i.best_peak_negative_nm(), 20.0);
  EXPECT_TRUE(std::isnan(i.agonist_antagonist_ratio()));
}

TEST(IdlMapping, ASafetyEventInTheApisUnits) {
  session::SafetyNotice n;
  n.event.t_s = 3.25;
  n.event.kind = "force_over_limit";
  n.event.action = "quick_stop";
  n.event.leg = 2;
  n.event.value = 812.0;
  n.event.limit = 800.0;
  n.event.unit = "N";
  n.event.session_id = 42;
  const auto e = safety_event(n, "ankle-1", 1.8e9);
  EXPECT_EQ(e.device_id(), "ankle-1");
  EXPECT_EQ(e.session_id(), 42);
  EXPECT_DOUBLE_EQ(e.stamp_unix_s(), 1.8e9);
  EXPECT_DOUBLE_EQ(e.t_s(), 3.25);
  EXPECT_EQ(e.kind(), "force_over_limit");
  EXPECT_EQ(e.action(), "quick_stop");
  EXPECT_EQ(e.leg(), 2);
  EXPECT_DOUBLE_EQ(e.value(), 812.0);
  EXPECT_DOUBLE_EQ(e.limit(), 800.0);
  EXPECT_EQ(e.unit(), "N");
  EXPECT_TRUE(fields_left_default(e).empty()) << ::testing::PrintToString(fields_left_default(e));

  // Outside a session and with no single leg: the IDL's 0 for both.
  n.event.leg.reset();
  n.event.session_id.reset();
  const auto outside = safety_event(n, "ankle-1", 1.8e9);
  EXPECT_EQ(outside.leg(), 0);
  EXPECT_EQ(outside.session_id(), 0);
}

TEST(IdlMapping, AStorageWarningIsASafetyEventOfItsOwnKind) {
  const session::StorageWarning w{7.5, 42, "the telemetry could not be saved"};
  const auto e = safety_event(w, "ankle-1", 1.8e9);
  EXPECT_EQ(e.device_id(), "ankle-1");
  EXPECT_EQ(e.session_id(), 42);
  EXPECT_DOUBLE_EQ(e.stamp_unix_s(), 1.8e9);
  EXPECT_DOUBLE_EQ(e.t_s(), 7.5);
  EXPECT_EQ(e.kind(), "storage_failed");
  EXPECT_EQ(e.action(), "none");
  EXPECT_EQ(e.leg(), 0);
}

TEST(IdlMapping, TheCheckOfDefaultFieldsFindsADroppedField) {
  // The walk above would miss nothing only if it can see a field left at its default.
  auto s = session_state({42, "P-7", control::SessionState::paused, 3, 6, 61.5}, "ankle-1", 1.8e9);
  s.cycles(0);
  EXPECT_EQ(fields_left_default(s), std::vector<std::string>{"cycles"});
}

}  // namespace
}  // namespace ankle::dds
