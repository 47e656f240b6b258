// The robot's reader of the clinic's patients (clinic_link.hpp).
#include "clinic_link.hpp"

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <stdexcept>

#include "ankle_rehab.h"

namespace ankle::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {
constexpr const char* kTopic = "ankle_rehab_ClinicPatient";
}  // namespace

class ClinicLink::Listener final : public fdds::DataReaderListener {
 public:
  Listener(ClinicLink& link, Outbox& outbox) : link_(link), outbox_(outbox) {}
  void on_data_available(fdds::DataReader* reader) override {
    ankle_rehab::ClinicPatient p;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&p, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      try {
        outbox_.import_clinic_patient(p.origin_instance(), p.local_id(), p.record_json());
        ++link_.imported;
      } catch (const std::exception&) {
        ++link_.errors;  // the next merge of that patient brings it again
      }
    }
  }

 private:
  ClinicLink& link_;
  Outbox& outbox_;
};

ClinicLink::ClinicLink(Participant& participant, Outbox& outbox, bool secured)
    : participant_(participant), listener_(std::make_unique<Listener>(*this, outbox)) {
  subscriber_ = participant_.get().create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (subscriber_ == nullptr) throw std::runtime_error("DDS subscriber could not be created");
  fdds::DataReader* reader = subscriber_->create_datareader_with_profile(
      &participant_.topic(kTopic), kTopic, listener_.get(), fdds::StatusMask::all());
  if (reader == nullptr && secured)
    throw std::runtime_error(
        "the DDS permissions of this device do not let it read ankle_rehab_ClinicPatient: make "
        "its security files again with scripts/dds-security-init.sh (docs/clinic.md)");
  if (reader == nullptr)
    throw std::runtime_error("DDS data_reader profile 'ankle_rehab_ClinicPatient' is missing");
}

ClinicLink::~ClinicLink() {
  // The reader goes before its listener.
  if (subscriber_ != nullptr) {
    (void)subscriber_->delete_contained_entities();
    (void)participant_.get().delete_subscriber(subscriber_);
  }
}

}  // namespace ankle::dds
