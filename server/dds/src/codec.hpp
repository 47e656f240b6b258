// The generated IDL types' fields, listed once (visit()), and the single list of topics
// (for_each_topic). The field list makes a sample's JSON (sample_json.hpp) for the subscriber's
// callback, i.e. ankle-dds-logger's JSON lines, its only JSON; the publisher maps the typed
// notifications to these types without JSON (idl_mapping.hpp), and the tests walk every field
// of a mapped sample with it. No JSON here: the publisher's side includes this.
#pragma once

#include <string>
#include <type_traits>
#include <vector>

#include "ankle_rehab.h"
#include "ankle_rehabPubSubTypes.h"

namespace ankle::dds {

template <class M, class T>
concept Is = std::is_same_v<std::remove_const_t<M>, T>;

// DeviceIdentity's fields, which DeviceIdentity2 repeats (it is @final, so not derived).
template <class M, class V>
void visit_identity(M& m, V& v) {
  v("device_id", m.device_id());
  v("model", m.model());
  v("software_version", m.software_version());
  v("mode", m.mode());
  v("can_interface", m.can_interface());
  v("started_unix_s", m.started_unix_s());
}

template <Is<ankle_rehab::DeviceIdentity> M, class V>
void visit(M& m, V&& v) {
  visit_identity(m, v);
}

template <Is<ankle_rehab::DeviceIdentity2> M, class V>
void visit(M& m, V&& v) {
  visit_identity(m, v);
  v("store_instance", m.store_instance());
}

template <Is<ankle_rehab::DeviceState> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("stamp_unix_s", m.stamp_unix_s());
  v("state", m.state());
  v("latched", m.latched());
  v("faults", m.faults());
  v("strap_closed", m.strap_closed());
  v("buckle_powered", m.buckle_powered());
  v("pose_deg", m.pose_deg());
}

template <Is<ankle_rehab::SessionState> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("patient_pseudonym", m.patient_pseudonym());
  v("stamp_unix_s", m.stamp_unix_s());
  v("state", m.state());
  v("cycle", m.cycle());
  v("cycles", m.cycles());
  v("elapsed_s", m.elapsed_s());
}

template <Is<ankle_rehab::TelemetrySample> M, class V>
void visit(M& m, V&& v) {
  v("t_s", m.t_s());
  v("sample_unix_s", m.sample_unix_s());
  v("planned_pose_deg", m.planned_pose_deg());
  v("measured_pose_deg", m.measured_pose_deg());
  v("planned_rate_deg_s", m.planned_rate_deg_s());
  v("measured_rate_deg_s", m.measured_rate_deg_s());
  v("displacement_mm", m.displacement_mm());
  v("force_n", m.force_n());
}

template <Is<ankle_rehab::Telemetry> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("batch_seq", m.batch_seq());
  v("state", m.state());
  v("samples", m.samples());
}

template <Is<ankle_rehab::RepetitionReport> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("patient_pseudonym", m.patient_pseudonym());
  v("index", m.index());
  v("warmup", m.warmup());
  v("paused", m.paused());
  v("rom_positive_deg", m.rom_positive_deg());
  v("rom_negative_deg", m.rom_negative_deg());
  v("peak_force_n", m.peak_force_n());
  v("constant_speed_fraction", m.constant_speed_fraction());
  v("fluctuations", m.fluctuations());
  v("sparc", m.sparc());
  v("ldlj", m.ldlj());
  v("max_tracking_error_mm", m.max_tracking_error_mm());
  v("duration_s", m.duration_s());
  v("ended_unix_s", m.ended_unix_s());
  v("session_started_unix_s", m.session_started_unix_s());
  v("started_by", m.started_by());
  v("profile", m.profile());
  v("motion", m.motion());
  v("amplitude_deg", m.amplitude_deg());
  v("amplitude_neg_deg", m.amplitude_neg_deg());
  v("omega_max_deg_s", m.omega_max_deg_s());
}

template <Is<ankle_rehab::SessionSummary> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("patient_pseudonym", m.patient_pseudonym());
  v("outcome", m.outcome());
  v("profile", m.profile());
  v("motion", m.motion());
  v("amplitude_deg", m.amplitude_deg());
  v("amplitude_neg_deg", m.amplitude_neg_deg());
  v("omega_max_deg_s", m.omega_max_deg_s());
  v("cycles_planned", m.cycles_planned());
  v("repetitions", m.repetitions());
  v("duration_s", m.duration_s());
  v("rom_positive_deg", m.rom_positive_deg());
  v("rom_negative_deg", m.rom_negative_deg());
  v("peak_force_n", m.peak_force_n());
  v("mean_constant_speed_fraction", m.mean_constant_speed_fraction());
  v("mean_sparc", m.mean_sparc());
  v("fluctuations", m.fluctuations());
  v("max_tracking_error_mm", m.max_tracking_error_mm());
  v("safety_events", m.safety_events());
  v("started_unix_s", m.started_unix_s());
  v("ended_unix_s", m.ended_unix_s());
  v("started_by", m.started_by());
  v("ramp_s", m.ramp_s());
  v("hold_s", m.hold_s());
  v("warmup_cycles", m.warmup_cycles());
  v("planned_duration_s", m.planned_duration_s());
}

template <Is<ankle_rehab::AssessmentDirection> M, class V>
void visit(M& m, V&& v) {
  v("direction", m.direction());
  v("reached_deg", m.reached_deg());
  v("resistance_nm", m.resistance_nm());
  v("stop", m.stop());
}

template <Is<ankle_rehab::Assessment> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("patient_pseudonym", m.patient_pseudonym());
  v("outcome", m.outcome());
  v("motion", m.motion());
  v("torque_threshold_nm", m.torque_threshold_nm());
  v("speed_deg_s", m.speed_deg_s());
  v("directions", m.directions());
  v("started_unix_s", m.started_unix_s());
  v("ended_unix_s", m.ended_unix_s());
  v("started_by", m.started_by());
}

template <Is<ankle_rehab::StrengthResult> M, class V>
void visit(M& m, V&& v) {
  v("index", m.index());
  v("direction", m.direction());
  v("contraction", m.contraction());
  v("peak_nm", m.peak_nm());
  v("mean_nm", m.mean_nm());
  v("duration_s", m.duration_s());
  v("at_device_limit", m.at_device_limit());
  v("time_to_peak_s", m.time_to_peak_s());
  v("angle_deg", m.angle_deg());
  v("angle_error_deg", m.angle_error_deg());
  v("work_j", m.work_j());
  v("mean_power_w", m.mean_power_w());
  v("mean_speed_deg_s", m.mean_speed_deg_s());
}

template <Is<ankle_rehab::StrengthReport> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("patient_pseudonym", m.patient_pseudonym());
  v("outcome", m.outcome());
  v("end_reason", m.end_reason());
  v("mode", m.mode());
  v("motion", m.motion());
  v("side", m.side());
  v("results", m.results());
  v("best_peak_positive_nm", m.best_peak_positive_nm());
  v("best_peak_negative_nm", m.best_peak_negative_nm());
  v("work_positive_j", m.work_positive_j());
  v("work_negative_j", m.work_negative_j());
  v("agonist_antagonist_ratio", m.agonist_antagonist_ratio());
  v("started_unix_s", m.started_unix_s());
  v("ended_unix_s", m.ended_unix_s());
  v("started_by", m.started_by());
}

template <Is<ankle_rehab::SafetyEvent> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("session_id", m.session_id());
  v("stamp_unix_s", m.stamp_unix_s());
  v("t_s", m.t_s());
  v("kind", m.kind());
  v("action", m.action());
  v("leg", m.leg());
  v("value", m.value());
  v("limit", m.limit());
  v("unit", m.unit());
}

template <Is<ankle_rehab::Heartbeat> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("seq", m.seq());
  v("uptime_s", m.uptime_s());
  v("state", m.state());
  v("loop_live", m.loop_live());
}

template <Is<ankle_rehab::OutboxRecord> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("store_instance", m.store_instance());
  v("seq", m.seq());
  v("topic", m.topic());
  v("sample_json", m.sample_json());
}

template <Is<ankle_rehab::OutboxAck> M, class V>
void visit(M& m, V&& v) {
  v("device_id", m.device_id());
  v("store_instance", m.store_instance());
  v("seqs", m.seqs());
}

template <Is<ankle_rehab::ClinicPatient> M, class V>
void visit(M& m, V&& v) {
  v("origin_instance", m.origin_instance());
  v("local_id", m.local_id());
  v("pseudonym", m.pseudonym());
  v("record_json", m.record_json());
}

/// Calls f.template operator()<Type, PubSubType>(topic_name) for every topic.
template <class F>
void for_each_topic(F&& f) {
  f.template operator()<ankle_rehab::DeviceIdentity, ankle_rehab::DeviceIdentityPubSubType>(
      "ankle_rehab_DeviceIdentity");
  f.template operator()<ankle_rehab::DeviceIdentity2, ankle_rehab::DeviceIdentity2PubSubType>(
      "ankle_rehab_DeviceIdentity2");
  f.template operator()<ankle_rehab::DeviceState, ankle_rehab::DeviceStatePubSubType>(
      "ankle_rehab_DeviceState");
  f.template operator()<ankle_rehab::SessionState, ankle_rehab::SessionStatePubSubType>(
      "ankle_rehab_SessionState");
  f.template operator()<ankle_rehab::Telemetry, ankle_rehab::TelemetryPubSubType>(
      "ankle_rehab_Telemetry");
  f.template operator()<ankle_rehab::RepetitionReport, ankle_rehab::RepetitionReportPubSubType>(
      "ankle_rehab_RepetitionReport");
  f.template operator()<ankle_rehab::SessionSummary, ankle_rehab::SessionSummaryPubSubType>(
      "ankle_rehab_SessionSummary");
  f.template operator()<ankle_rehab::Assessment, ankle_rehab::AssessmentPubSubType>(
      "ankle_rehab_Assessment");
  f.template operator()<ankle_rehab::StrengthReport, ankle_rehab::StrengthReportPubSubType>(
      "ankle_rehab_StrengthReport");
  f.template operator()<ankle_rehab::SafetyEvent, ankle_rehab::SafetyEventPubSubType>(
      "ankle_rehab_SafetyEvent");
  f.template operator()<ankle_rehab::Heartbeat, ankle_rehab::HeartbeatPubSubType>(
      "ankle_rehab_Heartbeat");
  f.template operator()<ankle_rehab::OutboxRecord, ankle_rehab::OutboxRecordPubSubType>(
      "ankle_rehab_OutboxRecord");
  f.template operator()<ankle_rehab::OutboxAck, ankle_rehab::OutboxAckPubSubType>(
      "ankle_rehab_OutboxAck");
  f.template operator()<ankle_rehab::ClinicPatient, ankle_rehab::ClinicPatientPubSubType>(
      "ankle_rehab_ClinicPatient");
}

}  // namespace ankle::dds
