#include "dds_setup.hpp"

#include <unistd.h>

#include <chrono>

#include "ankle/device/log.hpp"

namespace ankle::daemon {

namespace {
std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0 || name[0] == '\0') return "unknown";
  return name;
}
}  // namespace

std::string device_id(const config::DdsSettings& setup) {
  return setup.device_id.empty() ? "ankle-" + host_name() : setup.device_id;
}

// The store refuses a change whose record the DDS side could not send (store.hpp).
static_assert(store::kMaxOutboxSampleBytes == dds::kMaxSampleTextBytes);

std::int64_t StoreOutbox::newest() {
  return store_.outbox_newest();
}

std::vector<dds::Outbox::Entry> StoreOutbox::pending(std::int64_t after, int limit) {
  std::vector<Entry> entries;
  for (store::OutboxEntry& e : store_.outbox_pending(after, limit))
    entries.push_back({e.seq, std::move(e.topic), std::move(e.sample)});
  return entries;
}

void StoreOutbox::acknowledge(const std::vector<std::int64_t>& seqs) {
  (void)store_.outbox_acknowledge(seqs);
}

void StoreOutbox::import_clinic_patient(const std::string& origin_instance, std::int64_t local_id,
                                        const std::string& record_json) {
  if (store_.import_clinic_patient(origin_instance, local_id, record_json, ceiling_) ==
      store::Store::ClinicImport::pseudonym_taken)
    log::info("dds", {{"msg",
                       "a clinic patient's pseudonym is taken here by another patient: "
                       "not imported"},
                      {"origin_instance", origin_instance},
                      {"local_id", local_id}});
  store_.import_clinic_history(origin_instance, local_id, record_json);
}

DeviceService::ClinicRecords clinic_records(const std::string& device_id) {
  return [device_id](const session::Notification& n) -> std::optional<store::OutboxRecord> {
    const double now_unix_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    std::optional<dds::ClinicRecord> record = dds::clinic_record(n, device_id, now_unix_s);
    if (!record) return std::nullopt;
    return store::OutboxRecord{std::move(record->topic), std::move(record->sample_json)};
  };
}

std::unique_ptr<dds::DdsPublisher> start_dds(const config::DdsSettings& setup, bool simulated,
                                             const std::string& can_uri,
                                             const std::string& store_instance,
                                             dds::Outbox* outbox) {
  if (!setup.enabled) return nullptr;
  dds::DdsOptions o;
  o.domain_id = setup.domain_id;
  o.profile_file = setup.profile_file;
  o.security_dir = setup.security_dir;
  // A simulated device keeps DDS on the machine unless told otherwise (docs/dds.md).
  const std::string secure = setup.security_dir.empty() ? "" : "secure_";
  o.participant_profile = !setup.participant_profile.empty() ? setup.participant_profile
                          : simulated                        ? "ankle_" + secure + "loopback"
                                                             : "ankle_" + secure + "network";
  dds::DeviceIdentity id;
  id.device_id = device_id(setup);
  id.software_version = ANKLE_VERSION;
  id.mode = simulated ? "simulated" : "hardware";
  id.can_interface = can_uri;
  id.store_instance = store_instance;
  auto publisher = std::make_unique<dds::DdsPublisher>(o, id, outbox);
  log::info("dds", {{"msg", "DDS on domain " + std::to_string(o.domain_id)},
                    {"domain_id", o.domain_id},
                    {"profile", o.participant_profile},
                    {"secured", !o.security_dir.empty()},
                    {"device_id", id.device_id},
                    {"store_instance", id.store_instance}});
  return publisher;
}

}  // namespace ankle::daemon
