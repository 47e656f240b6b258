# ankle_config: the device configuration file (TOML) to core types and the rooms' options,
# with errors that name the file, position and key; and where the shipped files (web/, idl/)
# are found. It links ankle_device for the loop rate's default and range (loop_rate.hpp),
# written there only.
ankle_library(ankle_config
  SOURCES src/bus_toml.cpp src/geometry_toml.cpp src/shipped_files.cpp
  PUBLIC_DEPS ankle_core ankle_safety ankle_device
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
# The installed layout relative to the installed executable (GNUInstallDirs, set at the top).
file(RELATIVE_PATH ankle_bindir_to_datadir ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/ankled)
# A property of the one source, so every variant (_asan, _tsan) compiles it the same.
set_property(SOURCE src/shipped_files.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             ANKLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
             ANKLE_BINDIR_TO_DATADIR="${ankle_bindir_to_datadir}")
