// The clinic view's HTTP side (docs/clinic.md, "The clinic view"): the records host serves
// JSON over the project's HTTP server (server/http) from the records database: every robot and
// its live state, the day's sessions across robots, each patient's progress over all robots.
// Its accounts and login rules are the tablet's: the robot's store code keeps them in a SQLite
// file of the records host's own (argon2id hashes, hashed expiring tokens), and the login
// back-off and password lane are the tablet API's (ankle/api/login.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace ankle::clinic {

struct ClinicViewOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;     ///< 0: any free port (ClinicView::port())
  std::string accounts_file;  ///< the records host's accounts (SQLite, `ankle-records user add`)
  std::string database;       ///< libpq's connection string of the records database
  /// The tablet's web/ tree, whose web/clinic/ page (and the style and charts it imports) the
  /// view serves at "/" (empty: the shipped one, config::shipped_web_dir()).
  std::string web_dir;
  double token_lifetime_s = 12 * 3600.0;
  int login_failures_per_minute = 5;  ///< per (user, address), then the back-off doubles
};

class ClinicView {
 public:
  /// Opens the accounts and binds (throws naming what failed).
  explicit ClinicView(const ClinicViewOptions& options);
  ~ClinicView();
  ClinicView(const ClinicView&) = delete;
  ClinicView& operator=(const ClinicView&) = delete;

  [[nodiscard]] std::uint16_t port() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// `ankle-records user add`: an account of the records host (the same rules as ankled's).
void add_clinic_user(const std::string& accounts_file, const std::string& name,
                     const std::string& role, const std::string& password);

}  // namespace ankle::clinic
