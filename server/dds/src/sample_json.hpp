// A DDS sample as one line of JSON, field by field from codec.hpp's visit(): ankle-dds-logger's
// JSON lines (the subscriber's callback) and the tests' walk over every field of a mapped sample.
// The subscriber calls it, and clinic_record() for an outbox row (clinic_record.cpp); no header of
// server/dds includes nlohmann (tests/docs/check_rooms.py): the encoding is sample_json.cpp's.
#pragma once

#include <string>

#include "ankle/records/records.hpp"
#include "ankle_rehab.h"

namespace ankle::dds {

/// `sample` as one JSON object (its IDL field names; NaN as null). Defined for every type
/// codec.hpp visits: the topics' types and the structs they hold.
template <class T>
[[nodiscard]] std::string sample_json(const T& sample);

/// An assessment's outbox record (docs/clinic.md, "History from every robot"): the sample's
/// JSON and `curves`, each direction's torque-angle curve by its name as the REST API gives it
/// (`[[angle_deg, resistance_nm], ...]`), which the DDS topic leaves out. Another robot of the
/// clinic takes the patient's passive torque curve from it.
[[nodiscard]] std::string assessment_record_json(const ankle_rehab::Assessment& sample,
                                                 const store::AssessmentResult& result);

}  // namespace ankle::dds
