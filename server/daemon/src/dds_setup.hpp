// Starting the DDS publisher the same way for `ankled` and `ankled run`: the participant
// profile follows the device (loopback-only on the simulated one), the device id defaults to
// the host name.
#pragma once

#include <memory>
#include <string>

#include "ankle/config/daemon_config.hpp"
#include "ankle/dds/dds.hpp"
#include "ankle/service/device_service.hpp"
#include "ankle/store/store.hpp"

namespace ankle::daemon {

/// The device's id (DDS topics, the FHIR export's Device): the configured one, else
/// "ankle-" + the host name.
std::string device_id(const config::DdsSettings& setup);

/// The clinic's outbox (docs/clinic.md) kept in the robot's store.
class StoreOutbox final : public dds::Outbox {
 public:
  /// `ceiling`: this device's hard limits, which the clinic's limits are clamped to.
  StoreOutbox(store::Store& store, const store::LimitCeiling& ceiling)
      : store_(store), ceiling_(ceiling) {}
  [[nodiscard]] std::int64_t newest() override;
  [[nodiscard]] std::vector<Entry> pending(std::int64_t after, int limit) override;
  void acknowledge(const std::vector<std::int64_t>& seqs) override;
  void import_clinic_patient(const std::string& origin_instance, std::int64_t local_id,
                             const std::string& record_json) override;

 private:
  store::Store& store_;
  store::LimitCeiling ceiling_;
};

/// The clinic's records of the robot `device_id` (dds::clinic_record()), for the hub to keep
/// in the outbox with the records themselves.
DeviceService::ClinicRecords clinic_records(const std::string& device_id);

/// nullptr when disabled; throws std::runtime_error with context when DDS cannot start.
/// `store_instance`: the store's UUID (DeviceIdentity2), "" where no store is kept;
/// `outbox`: the store's outbox (may be null: no store), outliving the publisher.
std::unique_ptr<dds::DdsPublisher> start_dds(const config::DdsSettings& setup, bool simulated,
                                             const std::string& can_uri,
                                             const std::string& store_instance,
                                             dds::Outbox* outbox = nullptr);

}  // namespace ankle::daemon
