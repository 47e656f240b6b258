#include "participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "ankle/config/shipped_files.hpp"
#include "codec.hpp"
#include "security.hpp"

namespace ankle::dds {

namespace fdds = eprosima::fastdds::dds;

const std::vector<std::string>& topic_names() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> n;
    for_each_topic([&n]<class T, class P>(const char* topic) { n.emplace_back(topic); });
    return n;
  }();
  return kNames;
}

std::string shipped_profile_file() {
  return config::shipped_dds_profile_file().string();
}

namespace {

/// Loads each profile file once per process (the factory is process-wide).
void load_profiles(const std::string& file) {
  static std::mutex mutex;
  static std::vector<std::string> loaded;
  const std::lock_guard lock(mutex);
  if (loaded.empty()) {
    // Fast DDS's warnings and errors (a refused handshake, a denied topic) go to stderr: stdout
    // carries the programs' own output (a JSON report, a logger's JSON lines).
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<fdds::StdoutErrConsumer>());
  }
  if (std::find(loaded.begin(), loaded.end(), file) != loaded.end()) return;
  if (!std::filesystem::exists(file))
    throw std::runtime_error("DDS profile file '" + file + "' does not exist");
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(file) !=
      ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("DDS profile file '" + file + "' could not be loaded (see above)");
  loaded.push_back(file);
}

/// Adds the security directory's files to a secure profile's plugins, after checking them. A
/// secure profile without a directory, or a directory with a plain profile, is refused: the
/// domain is never silently unsecured.
void apply_security(const DdsOptions& options, fdds::DomainParticipantQos& qos) {
  auto& properties = qos.properties().properties();
  auto has = [&](const std::string& name) {
    return std::any_of(properties.begin(), properties.end(),
                       [&](const auto& p) { return p.name() == name; });
  };
  const auto& plugins = security_plugins();
  const bool secure_profile =
      std::all_of(plugins.begin(), plugins.end(), [&](const auto& p) { return has(p.first); });
  if (options.security_dir.empty()) {
    if (has(plugins.front().first))
      throw std::runtime_error("DDS participant profile '" + options.participant_profile +
                               "' is secure: it needs a security directory "
                               "(scripts/dds-security-init.sh)");
    return;
  }
  if (!secure_profile)
    throw std::runtime_error("DDS security directory '" + options.security_dir +
                             "' given with participant profile '" + options.participant_profile +
                             "', which does not load the security plugins: use "
                             "ankle_secure_loopback or ankle_secure_network");
  // The files are the directory's, checked below: a profile naming its own would be loaded
  // instead of the ones checked.
  for (const auto& p : properties)
    if (p.name().rfind("dds.sec.auth.builtin.", 0) == 0 ||
        p.name().rfind("dds.sec.access.builtin.", 0) == 0)
      throw std::runtime_error("DDS participant profile '" + options.participant_profile +
                               "' sets " + p.name() +
                               " itself: the security files come from the security directory");
  const SecurityFiles files = security_files(options.security_dir);
  check_security_files(files, options.domain_id);
  for (const auto& [name, value] : security_file_properties(files))
    properties.emplace_back(name, value);
}

}  // namespace

Participant::Participant(const DdsOptions& options, const std::string& name) {
  const std::string file =
      options.profile_file.empty() ? shipped_profile_file() : options.profile_file;
  load_profiles(file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, qos) !=
      ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("DDS participant profile '" + options.participant_profile +
                             "' is not in '" + file + "'");
  qos.name(name);
  if (options.domain_id < 0 || options.domain_id > 232)
    throw std::runtime_error("DDS domain " + std::to_string(options.domain_id) +
                             " is outside 0..232");
  apply_security(options, qos);
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(options.domain_id), qos);
  if (participant_ == nullptr)
    throw std::runtime_error(
        "DDS participant on domain " + std::to_string(options.domain_id) + " with profile '" +
        options.participant_profile + "' could not be created" +
        (options.security_dir.empty() ? std::string()
                                      : " (the DDS security plugins refused the files of '" +
                                            options.security_dir + "': see the messages above)"));
  try {
    create_topics();
  } catch (...) {
    release();  // the destructor does not run for a constructor that throws
    throw;
  }
}

void Participant::create_topics() {
  for_each_topic([this]<class T, class P>(const char* topic) {
    fdds::TypeSupport type(new P());
    (void)type.register_type(participant_);
    fdds::Topic* t =
        participant_->create_topic(topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) throw std::runtime_error(std::string("DDS topic ") + topic + " not created");
    topics_[topic] = t;
  });
}

Participant::~Participant() {
  release();
}

void Participant::release() noexcept {
  if (participant_ == nullptr) return;
  (void)participant_->delete_contained_entities();
  (void)fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
  topics_.clear();
}

fdds::Topic& Participant::topic(const std::string& name) {
  const auto it = topics_.find(name);
  if (it == topics_.end()) throw std::invalid_argument("no DDS topic '" + name + "'");
  return *it->second;
}

}  // namespace ankle::dds
