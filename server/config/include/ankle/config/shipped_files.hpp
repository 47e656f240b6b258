// Where the files a program ships with (the tablet UI, the DDS profiles) are found at run time:
// under the install prefix for an installed binary, in the source tree for one run from the
// build tree. Every default path to a shipped file comes from here.
#pragma once

#include <filesystem>

namespace ankle::config {

/// The directory the shipped files are laid out in (`web/`, `idl/`): `<prefix>/share/ankled`
/// when the running executable sits in an installed `<prefix>/bin` beside it (the layout is
/// found relative to the executable, so any install prefix works), else the source tree this
/// build was configured from.
[[nodiscard]] const std::filesystem::path& shipped_files_dir();

/// The tablet UI: shipped_files_dir() / "web".
[[nodiscard]] std::filesystem::path shipped_web_dir();

/// The Fast DDS profiles (loopback and network participants): shipped_files_dir() / "idl" /
/// "ankle_dds_profiles.xml".
[[nodiscard]] std::filesystem::path shipped_dds_profile_file();

}  // namespace ankle::config
