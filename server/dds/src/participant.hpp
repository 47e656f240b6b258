// One DomainParticipant with every ankle_rehab type registered and every topic created,
// from the XML profiles: shared by the publisher and the subscriber.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <map>
#include <string>

#include "ankle/dds/dds.hpp"

namespace ankle::dds {

class Participant {
 public:
  /// Throws std::runtime_error with the file, profile and domain when it cannot.
  Participant(const DdsOptions& options, const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  [[nodiscard]] eprosima::fastdds::dds::DomainParticipant& get() { return *participant_; }
  /// Throws std::invalid_argument for a name not in topic_names().
  [[nodiscard]] eprosima::fastdds::dds::Topic& topic(const std::string& name);

 private:
  void create_topics();
  void release() noexcept;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

}  // namespace ankle::dds
