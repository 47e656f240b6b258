// ankle-records: the clinic records service (docs/clinic.md). Joins the robots' DDS domain and
// writes every robot's devices, states, sessions, repetition reports, summaries, assessments
// and safety events into PostgreSQL, exactly once; `--migrate-only` brings the database to
// this program's schema and exits.
#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <memory>
#include <pqxx/connection>
#include <pqxx/except>
#include <string>
#include <thread>

#include "CLI/CLI.hpp"
#include "ankle/clinic/clinic_view.hpp"
#include "ankle/clinic/records_config.hpp"
#include "ankle/clinic/records_service.hpp"
#include "ankle/clinic/schema.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

int run(int argc, char** argv) {
  CLI::App app("ankle-records: every robot's DDS records into the clinic's PostgreSQL");
  std::string config_path, database, security_dir, profile_file, participant_profile;
  int domain = -1;
  double offline_after_s = 0;
  bool migrate_only = false;
  std::string listen, accounts_file;
  app.add_option("--config", config_path, "TOML configuration file (docs/clinic.md)")
      ->check(CLI::ExistingFile);
  app.add_option("--database", database,
                 "libpq connection string or URI (default: the file's [database] connection, "
                 "else dbname=ankle_records)");
  app.add_option("--dds-domain", domain, "DDS domain id (default 0)")->check(CLI::Range(0, 232));
  app.add_option("--dds-profile", profile_file, "Fast DDS XML profile file (default: shipped)");
  app.add_option("--dds-participant-profile", participant_profile,
                 "participant profile: ankle_loopback (default), ankle_network, or their "
                 "ankle_secure_ twins with --dds-security");
  app.add_option("--dds-security", security_dir,
                 "DDS Security: the records role's directory of scripts/dds-security-init.sh");
  app.add_option("--offline-after-s", offline_after_s,
                 "a robot without a heartbeat for this long is offline (default: the file's "
                 "[service] offline_after_s, else 10)")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_flag("--migrate-only", migrate_only,
               "migrate the database to this program's schema and exit");
  app.add_option("--listen", listen,
                 "serve the clinic view on HOST:PORT (default: the file's [view] listen; none: "
                 "no view)");
  app.add_option("--accounts", accounts_file,
                 "the records host's accounts (SQLite; default: the file's [view] accounts)");

  CLI::App* user_cmd = app.add_subcommand("user", "the clinic view's accounts");
  user_cmd->require_subcommand(1);
  CLI::App* add_cmd = user_cmd->add_subcommand("add", "add an account (password on stdin)");
  std::string user_name, user_role;
  bool password_stdin = false;
  add_cmd->add_option("name", user_name, "user name")->required();
  add_cmd->add_option("--role", user_role, "therapist, observer or admin")->required();
  add_cmd->add_flag("--password-stdin", password_stdin, "read the password from stdin");
  CLI11_PARSE(app, argc, argv);

  ankle::clinic::RecordsConfig config;
  if (!config_path.empty()) ankle::clinic::load_records_config(config_path, config);
  if (!database.empty()) config.database = database;
  if (domain >= 0) config.dds.domain_id = domain;
  if (!profile_file.empty()) config.dds.profile_file = profile_file;
  if (!participant_profile.empty()) config.dds.participant_profile = participant_profile;
  if (!security_dir.empty()) config.dds.security_dir = security_dir;
  if (offline_after_s > 0)
    config.offline_after_ms = static_cast<std::int64_t>(offline_after_s * 1000.0);
  if (!listen.empty()) config.view_listen = listen;
  if (!accounts_file.empty()) config.view_accounts = accounts_file;
  config.apply_defaults();

  if (add_cmd->parsed()) {
    if (!password_stdin)
      throw std::runtime_error("give the password on stdin with --password-stdin");
    if (config.view_accounts.empty())
      throw ankle::clinic::RecordsConfigError("--accounts: the accounts file is needed");
    std::string password;
    std::getline(std::cin, password);
    ankle::clinic::add_clinic_user(config.view_accounts, user_name, user_role, password);
    std::cout << "ankle-records: user '" << user_name << "' (" << user_role << ") added\n";
    return 0;
  }

  if (migrate_only) {
    pqxx::connection connection(config.database);
    const int was = ankle::clinic::migrate(connection);
    std::cout << "ankle-records: schema " << ankle::clinic::schema_version() << " (was " << was
              << ")" << std::endl;
    return 0;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  ankle::clinic::RecordsService service(config);
  std::unique_ptr<ankle::clinic::ClinicView> view;
  if (!config.view_listen.empty()) {
    view = std::make_unique<ankle::clinic::ClinicView>(config.view_options());
    std::cerr << "ankle-records: clinic view at http://" << config.view_options().host << ':'
              << view->port() << "/" << std::endl;
  }
  std::cerr << "ankle-records: listening on domain " << config.dds.domain_id << " ("
            << config.dds.participant_profile << "), schema " << ankle::clinic::schema_version()
            << std::endl;
  while (!g_stop)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (view) view->stop();
  service.stop(5.0);
  const ankle::clinic::ServiceStats s = service.stats();
  std::cerr << "ankle-records: stopped: received " << s.received << ", inserted " << s.inserted
            << ", duplicates " << s.duplicates << ", conflicts " << s.conflicts << ", updated "
            << s.updated << ", refused " << s.refused << ", rejected " << s.rejected
            << ", reconnects " << s.reconnects << ", held " << s.held << ", acknowledged "
            << s.acknowledged << std::endl;
  std::cerr << "ankle-records: transactions: " << service.transaction_summary() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const ankle::clinic::SchemaTooNew& e) {
    std::cerr << "ankle-records: " << e.what() << '\n';
    return 3;
  } catch (const ankle::clinic::RecordsConfigError& e) {
    std::cerr << "ankle-records: " << e.what() << '\n';
    return 2;
  } catch (const pqxx::broken_connection& e) {
    std::cerr << "ankle-records: cannot connect to the records database: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "ankle-records: " << e.what() << '\n';
    return 1;
  }
}
