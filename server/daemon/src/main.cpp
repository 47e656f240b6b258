// ankled: the ankle robot's device server. Subcommands:
//   ankled run ...   one headless session (commissioning, automated checks)
#include <CLI/CLI.hpp>
#include <iostream>

#include "ankle/canopen/master.hpp"
#include "ankle/cli/args.hpp"
#include "ankle/config/geometry_toml.hpp"
#include "run_command.hpp"

namespace {

int dispatch(int argc, char** argv) {
  CLI::App app{"ankled: device server of the 3-UPRU/S ankle rehabilitation robot"};
  app.require_subcommand(1);
  ankle::daemon::RunOptions run;
  CLI::App* run_cmd =
      app.add_subcommand("run", "run one session headless and print a JSON summary");
  run.add_to(*run_cmd);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  }
  if (run_cmd->parsed()) return ankle::daemon::run_session(run);
  return ankle::daemon::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return dispatch(argc, argv);
  } catch (const ankle::cli::UsageError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  } catch (const ankle::config::ConfigError& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return ankle::daemon::kExitUsage;
  } catch (const ankle::canopen::BootError& e) {
    std::cerr << "ankled: error: the device did not boot: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "ankled: error: " << e.what() << '\n';
    return 1;
  }
}
