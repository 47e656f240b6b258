// The robot's reader of the clinic's patients (docs/clinic.md, "Patients across robots"): the
// records service's ClinicPatient samples (from the `records` role only on a secured domain, as
// OutboxAck), each handed to the store's import on Fast DDS's listener thread, never the
// control loop's. The robot's second subscription.
#pragma once

#include <atomic>
#include <cstdint>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <memory>

#include "ankle/dds/dds.hpp"
#include "participant.hpp"

namespace ankle::dds {

class ClinicLink {
 public:
  /// Throws std::runtime_error when the reader cannot be made (on a secured domain: the
  /// device's permissions do not grant reading ClinicPatient).
  ClinicLink(Participant& participant, Outbox& outbox, bool secured);
  ~ClinicLink();
  ClinicLink(const ClinicLink&) = delete;
  ClinicLink& operator=(const ClinicLink&) = delete;

  std::atomic<std::uint64_t> imported{0}, errors{0};

 private:
  class Listener;
  Participant& participant_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
};

}  // namespace ankle::dds
