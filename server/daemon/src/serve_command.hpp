// `ankled` serving: configuration, the data directory and database, the device service,
// the HTTP/WebSocket endpoint, systemd readiness and watchdog, and an orderly shutdown on
// SIGTERM/SIGINT. `ankled user add` manages accounts in the same database.
#pragma once

#include <string>

namespace ankle::daemon {

struct ServeOptions {
  std::string config_path;
  std::string listen;     ///< overrides [server].listen
  std::string data_dir;   ///< overrides [server].data_dir
  std::string web_dir;    ///< overrides [server].web_dir
  bool simulate = false;  ///< force the simulated device
};

int serve(const ServeOptions& options);

struct UserAddOptions {
  std::string config_path, data_dir, name, role;
  bool password_stdin = false;
};
int user_add(const UserAddOptions& options);

/// The data directory the options and config name, created if needed.
std::string resolve_data_dir(const std::string& configured);

}  // namespace ankle::daemon
