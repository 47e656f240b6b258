// ankle-records' configuration: a TOML file like ankled's (docs/clinic.md), each error naming
// the file, position and key, unknown keys refused.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "ankle/clinic/clinic_view.hpp"
#include "ankle/dds/dds.hpp"

namespace ankle::clinic {

class RecordsConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RecordsConfig {
  /// libpq's connection string ("host=/run/postgresql dbname=ankle_records") or URI.
  std::string database = "dbname=ankle_records";
  /// The robots' domain; the participant profile "" is chosen by apply_defaults().
  dds::DdsOptions dds{
      .domain_id = 0, .profile_file = "", .participant_profile = "", .security_dir = ""};
  /// Samples taken from DDS and not yet written; when it is full, samples are refused (said on
  /// stderr and counted), so that DDS's threads never wait for the database.
  std::size_t queue_capacity = 65536;
  /// A robot without a heartbeat for this long is offline since its last one (heartbeats come
  /// twice a second).
  std::int64_t offline_after_ms = 10'000;

  /// The clinic view (clinic_view.hpp): "HOST:PORT" ("": none), and the accounts' file.
  std::string view_listen;
  std::string view_accounts;
  /// view_listen and view_accounts as the view's options (throws RecordsConfigError on a
  /// listen address that is not HOST:PORT, or a view without an accounts file).
  [[nodiscard]] ClinicViewOptions view_options() const;

  /// ankle_loopback (ankle_secure_loopback with a security directory) where none was named.
  void apply_defaults();
};

/// Reads `file` over `config` (keys it lacks keep their values). Throws RecordsConfigError.
void load_records_config(const std::filesystem::path& file, RecordsConfig& config);

}  // namespace ankle::clinic
