// The outbox row of a clinic record (docs/clinic.md, "The outbox"): the record's topic and its
// sample's JSON, as the OutboxRecord carries it. Made on the hub's thread, which writes it in
// the store's transaction of the record itself; the publisher only reads the outbox.
#include <type_traits>

#include "ankle/dds/dds.hpp"
#include "record_samples.hpp"
#include "sample_json.hpp"

namespace ankle::dds {

std::optional<ClinicRecord> clinic_record(const session::Notification& n,
                                          const std::string& device_id, double stamp_unix_s) {
  std::optional<ClinicRecord> record;
  (void)for_record(n, device_id, stamp_unix_s, [&](const char* topic, const auto& sample) {
    using Sample = std::remove_cvref_t<decltype(sample)>;
    // An assessment's carries its curves, which its DDS topic leaves out, for the clinic's
    // other robots.
    if constexpr (std::is_same_v<Sample, ankle_rehab::Assessment>)
      record = ClinicRecord{
          topic, assessment_record_json(sample, std::get<session::AssessmentNotice>(n).result)};
    else
      record = ClinicRecord{topic, sample_json(sample)};
  });
  return record;
}

}  // namespace ankle::dds
