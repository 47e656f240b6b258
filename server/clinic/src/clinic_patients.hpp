// A robot's patient change (its outbox's `clinic_patient_change` record, docs/clinic.md) into
// the records database: kept as it came, once by (robot, outbox sequence), and merged into the
// clinic patient it names (ankle/clinic/patient_merge.hpp), in one transaction.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <pqxx/connection>
#include <pqxx/transaction>
#include <string>
#include <vector>

#include "ankle/clinic/records_writer.hpp"

namespace ankle::clinic {

/// The outbox topic of a robot's patient change (server/store's store_clinic.cpp).
inline constexpr const char* kPatientChangeTopic = "clinic_patient_change";

/// Prepares the statements on `connection` (RecordsWriter::prepare).
void prepare_patient_changes(pqxx::connection& connection);

/// duplicate (the same sample under (device, seq) already kept) or conflict (a differing one:
/// the first kept, the conflict written and `w` committed); nullopt when new.
[[nodiscard]] std::optional<WriteResult> seen_before(pqxx::work& w, const char* topic,
                                                     std::int64_t device, std::int64_t seq,
                                                     const std::string& text);

/// inserted, duplicate (the same change again) or conflict (a differing one under the same
/// sequence: the first kept); throws as RecordsWriter::write.
WriteResult write_patient_change(pqxx::connection& connection, std::int64_t device,
                                 std::int64_t seq, const nlohmann::json& change);

/// A clinic patient as published to the robots (ClinicPatient).
struct ClinicPatientRecord {
  std::string origin_instance;
  std::int64_t local_id = 0;
  std::string pseudonym;
  /// {"fields": {...}, "clocks": {...}, "origin_device": the device id of the robot that
  /// registered them, as last seen, "possible_duplicates": [{"origin_instance", "local_id",
  /// "robot"}: the other clinic patients of this pseudonym], "merged_into": {"origin_instance",
  /// "local_id"} or null, "merged_from": [{"origin_instance", "local_id", "robot"}]}
  std::string record_json;
};

/// Every clinic patient, or (origin_instance not empty) the one of that clinic id with those
/// its change concerns too (the others of its pseudonym, the one it was merged into and those
/// merged into it); the merged ones first.
[[nodiscard]] std::vector<ClinicPatientRecord> read_clinic_patients(
    pqxx::connection& connection, const std::string& origin_instance = "",
    std::int64_t local_id = 0);

}  // namespace ankle::clinic
