// A patient's record as an HL7 FHIR R4 Bundle (docs/api.md, "FHIR export"): the Patient by
// pseudonym only (no name), the device as a Device, a Procedure per session and, per session,
// an Observation for each direction's range of motion (therapy: the best angle reached in the
// comparable repetitions; assessment: the passive range found, with the resistance there) or
// each direction's peak torque (an active session), on the ankle's side. Codes are SNOMED CT
// where a concept exists, else the project's CodeSystem kFhirCodeSystem; units UCUM.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ankle/records/records.hpp"

namespace ankle::json {

/// The project's own CodeSystem: the measures and programs SNOMED CT and LOINC have no code
/// for (each listed in docs/api.md).
inline constexpr const char* kFhirCodeSystem = "urn:ankle-rehab:fhir:CodeSystem:ankle-measures";

/// A robot the sessions of an export ran on: a Device of the Bundle.
struct FhirDevice {
  std::string device_id;         ///< its id (DDS), the Device's identifier
  std::string software_version;  ///< its ankled's
};

/// What one export covers.
struct FhirExport {
  store::Patient patient;
  /// The patient's sessions, each with its repetitions and active results (Store::session). A
  /// session whose `robot` is set ran on that robot (one of `devices`), else on `device_id`.
  std::vector<store::Session> sessions;
  /// Who exports: the robot's device id (a robot's own export), or the clinic's records
  /// (kFhirClinicExporter), naming the patient's identifier and the Bundle's.
  std::string device_id;
  /// The robots the sessions ran on (a robot's own export: itself), each a Device.
  std::vector<FhirDevice> devices;
  double exported_at = 0.0;  ///< Unix s: the Bundle's timestamp
};

/// The exporter of the clinic's records (ankle-records, docs/clinic.md): the patient by the
/// clinic's pseudonym, each session by its robot's identifiers, as that robot's own export has
/// them.
inline constexpr const char* kFhirClinicExporter = "clinic";

/// The Bundle (type "collection"), every reference inside it by urn:uuid (stable: the same
/// record gets the same uuid in every export of the same device).
nlohmann::json fhir_bundle(const FhirExport& e);

/// A Unix time as FHIR's instant/dateTime: UTC, milliseconds, "Z".
std::string fhir_instant(double unix_s);

}  // namespace ankle::json
