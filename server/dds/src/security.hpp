// DDS Security 1.1 for one participant (docs/dds.md, "Securing the domain"): the files of a
// role's directory (scripts/dds-security-init.sh) are checked here before Fast DDS sees them,
// so that a missing, unsigned, expired or mismatched file stops start-up with a message that
// names the file and the fault (the plugins' own refusal names neither), then handed to the
// builtin plugins as participant properties. Start-up code: throws std::runtime_error.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace ankle::dds {

/// The files of one role's directory, by the names the init script gives them.
struct SecurityFiles {
  std::string identity_ca, certificate, private_key;    ///< authentication (PKI-DH)
  std::string permissions_ca, governance, permissions;  ///< access control
};
[[nodiscard]] SecurityFiles security_files(const std::string& dir);

/// Checks that every file exists; the certificate is valid now, chains to the identity CA and
/// matches the private key; governance and permissions are S/MIME-signed by the permissions
/// CA; governance has a rule for `domain_id`; permissions grant the certificate's subject,
/// valid now. Throws std::runtime_error naming the file and what is wrong.
void check_security_files(const SecurityFiles& files, int domain_id);

/// The builtin plugins' file properties ("file://" URIs), as (name, value).
[[nodiscard]] std::vector<std::pair<std::string, std::string>> security_file_properties(
    const SecurityFiles& files);

/// The three plugin properties a secure participant profile sets.
[[nodiscard]] const std::vector<std::pair<std::string, std::string>>& security_plugins();

}  // namespace ankle::dds
