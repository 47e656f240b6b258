// ankled: the ankle robot's device server.
//   ankled [--config FILE] [--listen HOST:PORT] [--data-dir DIR] [--web-dir DIR] [--simulate]
//   ankled --print-default-config
//   ankled run ...                   one headless session (commissioning, automated checks)
//   ankled user add NAME --role R --password-stdin
#include <CLI/CLI.hpp>
#include <iostream>

#include "ankle/canopen/master.hpp"
#include "ankle/cli/args.hpp"
#include "ankle/config/daemon_config.hpp"
#include "ankle/config/geometry_toml.hpp"
#include "ankle/device/log.hpp"
#include "ankle/rt/realtime.hpp"
#include "ankle/service/boot_refusal.hpp"
#include "ankle/store/store.hpp"
#include "run_command.hpp"
#include "serve_command.hpp"

namespace {

int dispatch(int argc, char** argv) {
  CLI::App app{"ankled: device server of the 3-UPRU/S ankle rehabilitation robot"};
  app.require_subcommand(0, 1);
  ankle::daemon::ServeOptions serve;
  bool print_config = false;
  app.add_option("--config", serve.config_path, "configuration file (TOML)");
  app.add_option("--listen", serve.listen, "HOST:PORT to serve on (default 127.0.0.1:8080)");
  app.add_option("--data-dir", serve.data_dir, "where the database lives");
  app.add_option("--web-dir", serve.web_dir, "the tablet UI to serve");
  app.add_flag("--simulate", serve.simulate, "use the built-in simulated device");
  app.add_flag("--print-default-config", print_config, "print the default configuration");

  ankle::daemon::RunOptions run;
  CLI::App* run_cmd =
      app.add_subcommand("run", "run one session headless and print a JSON summary");
  run.add_to(*run_cmd);

  CLI::App* user_cmd = app.add_subcommand("user", "manage user accounts");
  user_cmd->require_subcommand(1);
  ankle::daemon::UserAddOptions user;
  CLI::App* add_cmd = user_cmd->add_subcommand("add", "add a user");
  add_cmd->add_option("name", user.name, "user name")->required();
  add_cmd->add_option("--role", user.role, "therapist, observer or admin")->required();
  add_cmd->add_flag("--password-stdin", user.password_stdin, "read the password from stdin");
  add_cmd->add_option("--config", user.config_path, "configuration file (TOML)");
  add_cmd->add_option("--data-dir", user.data_dir, "where the database lives");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  }
  if (print_config) {
    std::cout << ankle::config::default_daemon_config_toml();
    return 0;
  }
  if (run_cmd->parsed()) return ankle::daemon::run_session(run);
  if (add_cmd->parsed()) return ankle::daemon::user_add(user);
  return ankle::daemon::serve(serve);
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread exists (see set_default_thread_stack: locked memory per thread).
  if (const std::string e =
          ankle::rt::set_default_thread_stack(ankle::rt::kDefaultThreadStackBytes);
      !e.empty())
    std::cerr << "ankled: " << e << '\n';
  try {
    return dispatch(argc, argv);
  } catch (const ankle::cli::UsageError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  } catch (const ankle::config::ConfigError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  } catch (const ankle::canopen::BootError& e) {
    // `ankled run`: the node is refused and nothing was enabled (`ankled` itself serves on with
    // the refusal, DeviceService). The log line is for the journal and the integrator's tools,
    // the sentence for the person at the terminal.
    ankle::daemon::log_boot_refusal(ankle::daemon::refusal_of(e));
    std::cerr << "ankled: error: the device did not boot: " << e.what() << '\n';
    return 1;
  } catch (const ankle::store::StoreError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return 1;
  }
}
