// Starting the DDS publisher the same way for `ankled` and `ankled run`: the participant
// profile follows the device (loopback-only on the simulated one), the device id defaults to
// the host name.
#pragma once

#include <memory>
#include <string>

#include "ankle/dds/dds.hpp"

namespace ankle::daemon {

struct DdsSetup {
  bool enabled = true;
  int domain_id = 0;
  std::string profile_file, participant_profile;  ///< empty: the defaults (dds_setup.cpp)
  std::string device_id;                          ///< empty: "ankle-" + host name
  std::string security_dir;  ///< DDS Security: the device's directory; empty: plain DDS
};

/// nullptr when disabled; throws std::runtime_error with context when DDS cannot start.
std::unique_ptr<dds::DdsPublisher> start_dds(const DdsSetup& setup, bool simulated,
                                             const std::string& can_uri);

}  // namespace ankle::daemon
