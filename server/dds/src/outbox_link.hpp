// The robot's side of the clinic's outbox (docs/clinic.md, issue 29): each record the robot's
// store (Outbox) gains, in the record's own transaction, goes out as an OutboxRecord with its
// sequence number; the records
// service's OutboxAcks (the robot's one subscription, from the `records` role only on a secured
// domain) make the store forget them; what stays unacknowledged is published again from the
// store, a bounded page at a time, from the publisher's thread (never the control loop's), each
// record when its resend interval has passed (resend_schedule.hpp: 3 s, doubling to 60 s).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <memory>
#include <string>

#include "ankle/dds/dds.hpp"
#include "participant.hpp"
#include "resend_schedule.hpp"

namespace ankle::dds {

class OutboxLink {
 public:
  /// Throws std::runtime_error when the OutboxAck reader cannot be made (on a secured domain:
  /// the device's permissions do not grant reading it).
  OutboxLink(Participant& participant, eprosima::fastdds::dds::DataWriter& record_writer,
             Outbox& outbox, const DeviceIdentity& identity, bool secured);
  ~OutboxLink();
  OutboxLink(const OutboxLink&) = delete;
  OutboxLink& operator=(const OutboxLink&) = delete;

  /// Publishes the records the outbox gained since the last call (or since the link was made);
  /// the publisher's thread.
  void publish_new();
  /// Publishes again those of the next page of unacknowledged records that are due
  /// (ResendSchedule); the publisher's thread, called at least every kPeriod.
  void resend_due();

  static constexpr auto kPeriod = std::chrono::milliseconds(250);

  std::atomic<std::uint64_t> resent{0}, acknowledged{0}, errors{0};

 private:
  class AckListener;
  void publish(std::int64_t seq, const std::string& topic, const std::string& sample_json);

  Participant& participant_;
  eprosima::fastdds::dds::DataWriter& writer_;
  Outbox& outbox_;
  const DeviceIdentity& identity_;
  std::unique_ptr<AckListener> listener_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  // The publisher's thread's own.
  ResendSchedule schedule_;
  std::uint32_t matches_seen_ = 0;  ///< OutboxRecord readers matched so far (a new one: reset)
  std::int64_t cursor_ = 0;
  std::int64_t published_up_to_ = 0;  ///< the newest record publish_new() has seen
  std::chrono::steady_clock::time_point last_pass_{};
  // From the acknowledgements' thread: when the last arrived, and whether one came after a
  // silence longer than the first interval (the service back: the intervals start again).
  std::atomic<std::chrono::steady_clock::rep> last_ack_at_{0};
  std::atomic<bool> acks_resumed_{false};
};

}  // namespace ankle::dds
