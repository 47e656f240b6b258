// Which notifications are the clinic's records (docs/clinic.md, "The outbox"), and the IDL
// sample of each on its own topic: one dispatch for the publisher, which writes the sample on
// its topic, and for clinic_record(), which makes the outbox row the hub writes with the record
// in the store. Private to server/dds: it names the generated types.
#pragma once

#include <string>
#include <variant>

#include "ankle/session/notification.hpp"
#include "idl_mapping.hpp"

namespace ankle::dds {

/// Hands the record `n` makes to `out(topic, sample)` (its topic's name and IDL sample) and
/// returns true; false for a notification that is no record (telemetry, an assessment's
/// direction, an active session's single result). `stamp_unix_s` stamps a sample whose type
/// has a time of publication.
template <class Out>
bool for_record(const session::Notification& n, const std::string& device, double stamp_unix_s,
                Out&& out) {
  if (const auto* e = std::get_if<session::SafetyNotice>(&n)) {
    auto sample = safety_event(*e, device, stamp_unix_s);
    out("ankle_rehab_SafetyEvent", sample);
  } else if (const auto* w = std::get_if<session::StorageWarning>(&n)) {
    auto sample = safety_event(*w, device, stamp_unix_s);
    out("ankle_rehab_SafetyEvent", sample);
  } else if (const auto* s = std::get_if<session::SessionStateNotice>(&n)) {
    auto sample = session_state(*s, device, stamp_unix_s);
    out("ankle_rehab_SessionState", sample);
  } else if (const auto* r = std::get_if<session::RepetitionNotice>(&n)) {
    auto sample = repetition_report(*r, device);
    out("ankle_rehab_RepetitionReport", sample);
  } else if (const auto* m = std::get_if<session::SummaryNotice>(&n)) {
    auto sample = session_summary(*m, device);
    out("ankle_rehab_SessionSummary", sample);
  } else if (const auto* a = std::get_if<session::AssessmentNotice>(&n)) {
    auto sample = assessment(*a, device);
    out("ankle_rehab_Assessment", sample);
  } else if (const auto* active = std::get_if<session::ActiveNotice>(&n)) {
    auto sample = strength_report(*active, device);
    out("ankle_rehab_StrengthReport", sample);
  } else {
    return false;
  }
  return true;
}

}  // namespace ankle::dds
