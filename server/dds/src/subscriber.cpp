#include <fastdds/dds/core/status/LivelinessChangedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "ankle/dds/dds.hpp"
#include "codec.hpp"
#include "participant.hpp"
#include "sample_json.hpp"

namespace ankle::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {

/// Takes every sample of one topic and hands it on as JSON text, one call at a time across
/// topics.
template <class T>
class JsonListener final : public fdds::DataReaderListener {
 public:
  JsonListener(std::string topic, const DdsSubscriber::OnSample& on_sample, std::mutex& mutex)
      : topic_(std::move(topic)), on_sample_(on_sample), mutex_(mutex) {}

  void on_data_available(fdds::DataReader* reader) override {
    T sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // an instance disposed or unregistered
      const std::string text = sample_json(sample);
      const std::lock_guard lock(mutex_);
      on_sample_(topic_, text);
    }
  }

  void on_liveliness_changed(fdds::DataReader*,
                             const fdds::LivelinessChangedStatus& status) override {
    const nlohmann::json j = {
        {"liveliness",
         {{"alive_count", status.alive_count}, {"not_alive_count", status.not_alive_count}}}};
    const std::string text = j.dump();
    const std::lock_guard lock(mutex_);
    on_sample_(topic_, text);
  }

 private:
  std::string topic_;
  const DdsSubscriber::OnSample& on_sample_;
  std::mutex& mutex_;
};

}  // namespace

struct DdsSubscriber::Impl {
  Impl(const DdsOptions& options, const std::vector<std::string>& wanted, OnSample callback)
      : on_sample(std::move(callback)), participant(options, "ankle-dds-subscriber") {
    for (const std::string& t : wanted)
      if (std::find(topic_names().begin(), topic_names().end(), t) == topic_names().end())
        throw std::invalid_argument("no DDS topic '" + t + "'");
    subscriber = participant.get().create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (subscriber == nullptr) throw std::runtime_error("DDS subscriber could not be created");
    for_each_topic([&]<class T, class P>(const char* topic) {
      if (!wanted.empty() && std::find(wanted.begin(), wanted.end(), topic) == wanted.end()) return;
      auto listener = std::make_unique<JsonListener<T>>(topic, on_sample, mutex);
      fdds::DataReader* r = subscriber->create_datareader_with_profile(
          &participant.topic(topic), topic, listener.get(), fdds::StatusMask::all());
      if (r == nullptr && !options.security_dir.empty()) {
        // Access control: this participant's permissions do not grant the topic.
        refused.emplace_back(topic);
        return;
      }
      if (r == nullptr)
        throw std::runtime_error(std::string("DDS data_reader profile '") + topic +
                                 "' is missing from the profile file, or invalid");
      listeners.push_back(std::move(listener));
    });
    if (listeners.empty())
      throw std::runtime_error("the DDS permissions of '" + options.security_dir +
                               "' grant none of the topics asked for");
  }

  ~Impl() {
    // Readers go before their listeners.
    (void)participant.get().delete_contained_entities();
  }

  OnSample on_sample;
  std::vector<std::string> refused;
  std::mutex mutex;
  std::vector<std::unique_ptr<fdds::DataReaderListener>> listeners;
  Participant participant;
  fdds::Subscriber* subscriber = nullptr;
};

DdsSubscriber::DdsSubscriber(const DdsOptions& options, const std::vector<std::string>& topics,
                             OnSample on_sample)
    : impl_(std::make_unique<Impl>(options, topics, std::move(on_sample))) {}

const std::vector<std::string>& DdsSubscriber::refused_topics() const noexcept {
  return impl_->refused;
}

DdsSubscriber::~DdsSubscriber() = default;

namespace {

/// A writer of one of the records service's own topics on a subscriber's participant; throws
/// with `refused` when the permissions do not grant publishing it.
struct RecordsTopicWriter {
  RecordsTopicWriter(Participant& p, const char* topic, const char* refused) : participant(p) {
    publisher = participant.get().create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    if (publisher == nullptr) throw std::runtime_error("DDS publisher could not be created");
    writer = publisher->create_datawriter_with_profile(&participant.topic(topic), topic);
    if (writer == nullptr) {
      (void)participant.get().delete_publisher(publisher);
      throw std::runtime_error(refused);
    }
  }
  ~RecordsTopicWriter() {
    (void)publisher->delete_contained_entities();
    (void)participant.get().delete_publisher(publisher);
  }
  RecordsTopicWriter(const RecordsTopicWriter&) = delete;
  RecordsTopicWriter& operator=(const RecordsTopicWriter&) = delete;
  Participant& participant;
  fdds::Publisher* publisher = nullptr;
  fdds::DataWriter* writer = nullptr;
};

}  // namespace

struct OutboxAcknowledger::Impl {
  explicit Impl(DdsSubscriber::Impl& s)
      : out(s.participant, "ankle_rehab_OutboxAck",
            "no DDS writer of ankle_rehab_OutboxAck: the permissions do not let this participant "
            "acknowledge the robots' records (is it the records role's directory?)") {}
  static constexpr std::size_t kBound = 256;  // the IDL's sequence bound
  RecordsTopicWriter out;
};

OutboxAcknowledger::OutboxAcknowledger(DdsSubscriber& subscriber)
    : impl_(std::make_unique<Impl>(*subscriber.impl_)) {}

OutboxAcknowledger::~OutboxAcknowledger() = default;

bool OutboxAcknowledger::acknowledge(const std::string& device_id,
                                     const std::string& store_instance,
                                     const std::vector<std::int64_t>& seqs) {
  bool all = true;
  for (std::size_t i = 0; i < seqs.size(); i += Impl::kBound) {
    ankle_rehab::OutboxAck ack;
    ack.device_id(device_id);
    ack.store_instance(store_instance);
    const std::size_t end = std::min(seqs.size(), i + Impl::kBound);
    for (std::size_t j = i; j < end; ++j)
      ack.seqs().push_back(static_cast<std::uint64_t>(seqs[j]));
    all = impl_->out.writer->write(&ack) && all;
  }
  return all;
}

struct ClinicPatientPublisher::Impl {
  explicit Impl(DdsSubscriber::Impl& s)
      : out(s.participant, "ankle_rehab_ClinicPatient",
            "no DDS writer of ankle_rehab_ClinicPatient: the permissions do not let this "
            "participant publish the clinic's patients (is it the records role's directory?)") {}
  RecordsTopicWriter out;
};

ClinicPatientPublisher::ClinicPatientPublisher(DdsSubscriber& subscriber)
    : impl_(std::make_unique<Impl>(*subscriber.impl_)) {}

ClinicPatientPublisher::~ClinicPatientPublisher() = default;

bool ClinicPatientPublisher::publish(const std::string& origin_instance, std::int64_t local_id,
                                     const std::string& pseudonym, const std::string& record_json) {
  if (record_json.size() > kMaxSampleTextBytes) return false;
  ankle_rehab::ClinicPatient p;
  p.origin_instance(origin_instance);
  p.local_id(local_id);
  p.pseudonym(pseudonym);
  p.record_json(record_json);
  return impl_->out.writer->write(&p);
}

}  // namespace ankle::dds
