// Resolves the shipped-files directory once per process (shipped_files.hpp). ANKLE_SOURCE_DIR
// and ANKLE_BINDIR_TO_DATADIR (the install's bin → share/ankled, relative) are set by CMake.
#include "ankle/config/shipped_files.hpp"

#include <system_error>

namespace ankle::config {
namespace {

std::filesystem::path resolve() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    std::filesystem::path installed =
        (exe.parent_path() / ANKLE_BINDIR_TO_DATADIR).lexically_normal();
    // The web/ directory marks an installed layout; a build tree's bin/ has none beside it.
    if (std::filesystem::is_directory(installed / "web", ec)) return installed;
  }
  return ANKLE_SOURCE_DIR;
}

}  // namespace

const std::filesystem::path& shipped_files_dir() {
  static const std::filesystem::path kDir = resolve();
  return kDir;
}

std::filesystem::path shipped_web_dir() {
  return shipped_files_dir() / "web";
}

std::filesystem::path shipped_dds_profile_file() {
  return shipped_files_dir() / "idl" / "ankle_dds_profiles.xml";
}

}  // namespace ankle::config
