#include "outbox_link.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <stdexcept>
#include <vector>

#include "ankle_rehab.h"

namespace ankle::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {
constexpr const char* kAckTopic = "ankle_rehab_OutboxAck";
/// A page per pass: kOutboxResendPerS a second at one pass per kPeriod.
constexpr int kPage =
    DdsPublisher::kOutboxResendPerS * static_cast<int>(OutboxLink::kPeriod.count()) / 1000;
}  // namespace

/// Acknowledgements of this robot's store instance only: another robot's, or those of this
/// device id's earlier store (a re-imaged robot), name other sequences.
class OutboxLink::AckListener final : public fdds::DataReaderListener {
 public:
  explicit AckListener(OutboxLink& link) : link_(link) {}
  void on_data_available(fdds::DataReader* reader) override {
    ankle_rehab::OutboxAck ack;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&ack, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || ack.device_id() != link_.identity_.device_id ||
          ack.store_instance() != link_.identity_.store_instance)
        continue;
      const std::vector<std::int64_t> seqs(ack.seqs().begin(), ack.seqs().end());
      const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
      const auto before = link_.last_ack_at_.exchange(now);
      if (before == 0 ||
          std::chrono::steady_clock::duration(now - before) > ResendSchedule::kFirstInterval)
        link_.acks_resumed_ = true;
      try {
        link_.outbox_.acknowledge(seqs);
        link_.acknowledged += seqs.size();
      } catch (const std::exception&) {
        ++link_.errors;  // kept: it is sent again and acknowledged again
      }
    }
  }

 private:
  OutboxLink& link_;
};

OutboxLink::OutboxLink(Participant& participant, fdds::DataWriter& record_writer, Outbox& outbox,
                       const DeviceIdentity& identity, bool secured)
    : participant_(participant),
      writer_(record_writer),
      outbox_(outbox),
      identity_(identity),
      listener_(std::make_unique<AckListener>(*this)) {
  subscriber_ = participant_.get().create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (subscriber_ == nullptr) throw std::runtime_error("DDS subscriber could not be created");
  fdds::DataReader* reader = subscriber_->create_datareader_with_profile(
      &participant_.topic(kAckTopic), kAckTopic, listener_.get(), fdds::StatusMask::all());
  if (reader == nullptr && secured)
    throw std::runtime_error(
        "the DDS permissions of this device do not let it read ankle_rehab_OutboxAck: make "
        "its security files again with scripts/dds-security-init.sh (docs/clinic.md)");
  if (reader == nullptr)
    throw std::runtime_error("DDS data_reader profile 'ankle_rehab_OutboxAck' is missing");
  // What the outbox kept before this start is the resend pass's (resend_due): due at once, and
  // sent once a records service matches.
  published_up_to_ = outbox_.newest();
}

OutboxLink::~OutboxLink() {
  // The reader goes before its listener.
  if (subscriber_ != nullptr) {
    (void)subscriber_->delete_contained_entities();
    (void)participant_.get().delete_subscriber(subscriber_);
  }
}

void OutboxLink::publish_new() {
  // Not bounded by a page: each comes from a notification just handled, a few at a time.
  for (;;) {
    std::vector<Outbox::Entry> fresh;
    try {
      fresh = outbox_.pending(published_up_to_, kPage);
    } catch (const std::exception&) {
      ++errors;  // kept: the resend pass sends it
      return;
    }
    for (const Outbox::Entry& e : fresh)
      publish(e.seq, e.topic, e.sample_json);
    if (!fresh.empty()) published_up_to_ = fresh.back().seq;
    if (static_cast<int>(fresh.size()) < kPage) return;
  }
}

void OutboxLink::publish(std::int64_t seq, const std::string& topic,
                         const std::string& sample_json) {
  schedule_.sent(seq, std::chrono::steady_clock::now());
  if (sample_json.size() > kMaxSampleTextBytes) {
    // Not sent (it would arrive in fragments, dds.hpp): kept, counted, tried at its resends.
    ++errors;
    return;
  }
  ankle_rehab::OutboxRecord r;
  r.device_id(identity_.device_id);
  r.store_instance(identity_.store_instance);
  r.seq(static_cast<std::uint64_t>(seq));
  r.topic(topic);
  r.sample_json(sample_json);
  (void)writer_.write(&r);
}

void OutboxLink::resend_due() {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_pass_ < kPeriod) return;
  last_pass_ = now;
  if (acks_resumed_.exchange(false)) schedule_.restart_intervals();
  // Nobody to hear it (the service is away): nothing is sent, nothing read from the store.
  fdds::PublicationMatchedStatus matched;
  if (writer_.get_publication_matched_status(matched) != ReturnCode_t::RETCODE_OK ||
      matched.current_count == 0)
    return;
  // A records service matched since the last pass (started again after a kill, perhaps while
  // the old one's match lingered): it has heard nothing of what waits.
  if (static_cast<std::uint32_t>(matched.total_count) != matches_seen_) {
    matches_seen_ = static_cast<std::uint32_t>(matched.total_count);
    schedule_.restart_intervals();
  }
  std::vector<Outbox::Entry> page;
  try {
    page = outbox_.pending(cursor_, kPage);
  } catch (const std::exception&) {
    ++errors;
    return;
  }
  // A round starts at the oldest unacknowledged record: the schedule forgets those before it.
  if (cursor_ == 0) {
    if (page.empty())
      schedule_.forget_all();
    else
      schedule_.forget_before(page.front().seq);
  }
  // Round the whole outbox, a page per pass: a record the service never takes (it refuses it)
  // does not hold back those after it.
  cursor_ = static_cast<int>(page.size()) < kPage ? 0 : page.back().seq;
  for (const Outbox::Entry& e : page) {
    if (!schedule_.due(e.seq, now)) continue;
    publish(e.seq, e.topic, e.sample_json);
    ++resent;
    try {
      outbox_.resent(e.seq);
    } catch (const std::exception&) {
      ++errors;
    }
  }
}

}  // namespace ankle::dds
