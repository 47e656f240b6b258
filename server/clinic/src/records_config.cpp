// The records service's TOML file (records_config.hpp).
#include "ankle/clinic/records_config.hpp"

#include <toml++/toml.h>

#include <set>
#include <sstream>

namespace ankle::clinic {
namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const toml::node* node,
                       const std::string& key, const std::string& why) {
  std::ostringstream out;
  out << file.string();
  if (node != nullptr && node->source().begin)
    out << ':' << node->source().begin.line << ':' << node->source().begin.column;
  out << ": " << key << ": " << why;
  throw RecordsConfigError(out.str());
}

void only(const std::filesystem::path& file, const toml::table& table, const std::string& prefix,
          const std::set<std::string>& allowed) {
  for (const auto& [name, node] : table)
    if (allowed.count(std::string(name.str())) == 0)
      fail(file, &node, prefix + std::string(name.str()), "unknown key");
}

const toml::table* section(const std::filesystem::path& file, const toml::table& root,
                           const std::string& name) {
  const toml::node* node = root.get(name);
  if (node == nullptr) return nullptr;
  if (!node->is_table()) fail(file, node, name, "expected a table");
  return node->as_table();
}

void read_string(const std::filesystem::path& file, const toml::table* table,
                 const std::string& prefix, const std::string& key, std::string& out) {
  const toml::node* node = table == nullptr ? nullptr : table->get(key);
  if (node == nullptr) return;
  if (!node->is_string()) fail(file, node, prefix + key, "expected a string");
  out = *node->value<std::string>();
}

void read_integer(const std::filesystem::path& file, const toml::table* table,
                  const std::string& prefix, const std::string& key, std::int64_t low,
                  std::int64_t high, std::int64_t& out) {
  const toml::node* node = table == nullptr ? nullptr : table->get(key);
  if (node == nullptr) return;
  const auto value = node->value<std::int64_t>();
  if (!node->is_integer() || !value) fail(file, node, prefix + key, "expected an integer");
  if (*value < low || *value > high)
    fail(file, node, prefix + key,
         "must lie in " + std::to_string(low) + ".." + std::to_string(high));
  out = *value;
}

}  // namespace

void RecordsConfig::apply_defaults() {
  if (dds.participant_profile.empty())
    dds.participant_profile = dds.security_dir.empty() ? "ankle_loopback" : "ankle_secure_loopback";
}

ClinicViewOptions RecordsConfig::view_options() const {
  const auto colon = view_listen.rfind(':');
  int port = -1;
  if (colon != std::string::npos && colon > 0) {
    try {
      std::size_t used = 0;
      port = std::stoi(view_listen.substr(colon + 1), &used);
      if (used != view_listen.size() - colon - 1) port = -1;
    } catch (const std::exception&) {
      port = -1;
    }
  }
  if (port < 0 || port > 65535)
    throw RecordsConfigError("view listen '" + view_listen + "': expected HOST:PORT");
  if (view_accounts.empty())
    throw RecordsConfigError(
        "the clinic view needs its accounts file ([view] accounts, "
        "--accounts)");
  ClinicViewOptions o;
  o.host = view_listen.substr(0, colon);
  o.port = static_cast<std::uint16_t>(port);
  o.accounts_file = view_accounts;
  o.database = database;
  return o;
}

void load_records_config(const std::filesystem::path& file, RecordsConfig& config) {
  toml::table root;
  try {
    root = toml::parse_file(file.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << file.string() << ':' << e.source().begin.line << ':' << e.source().begin.column << ": "
        << e.description();
    throw RecordsConfigError(out.str());
  }
  only(file, root, "", {"database", "dds", "service", "view"});
  const toml::table* database = section(file, root, "database");
  if (database != nullptr) only(file, *database, "database.", {"connection"});
  read_string(file, database, "database.", "connection", config.database);

  const toml::table* dds = section(file, root, "dds");
  if (dds != nullptr)
    only(file, *dds, "dds.", {"domain_id", "profile_file", "participant_profile", "security"});
  std::int64_t domain = config.dds.domain_id;
  read_integer(file, dds, "dds.", "domain_id", 0, 232, domain);
  config.dds.domain_id = static_cast<int>(domain);
  read_string(file, dds, "dds.", "profile_file", config.dds.profile_file);
  read_string(file, dds, "dds.", "participant_profile", config.dds.participant_profile);
  read_string(file, dds, "dds.", "security", config.dds.security_dir);

  const toml::table* view = section(file, root, "view");
  if (view != nullptr) only(file, *view, "view.", {"listen", "accounts"});
  read_string(file, view, "view.", "listen", config.view_listen);
  read_string(file, view, "view.", "accounts", config.view_accounts);

  const toml::table* service = section(file, root, "service");
  if (service != nullptr) only(file, *service, "service.", {"queue_capacity", "offline_after_s"});
  auto capacity = static_cast<std::int64_t>(config.queue_capacity);
  read_integer(file, service, "service.", "queue_capacity", 16, 16'777'216, capacity);
  config.queue_capacity = static_cast<std::size_t>(capacity);
  const toml::node* offline = service == nullptr ? nullptr : service->get("offline_after_s");
  if (offline != nullptr) {
    const auto seconds = offline->value<double>();
    if (!seconds || !(offline->is_integer() || offline->is_floating_point()))
      fail(file, offline, "service.offline_after_s", "expected a number of seconds");
    if (*seconds < 1.0 || *seconds > 3600.0)
      fail(file, offline, "service.offline_after_s", "must lie in 1..3600");
    config.offline_after_ms = static_cast<std::int64_t>(*seconds * 1000.0);
  }
}

}  // namespace ankle::clinic
