# ankle_config: the device configuration file (TOML) to core types and the rooms' options,
# with errors that name the file, position and key. It links ankle_device for the loop rate's
# default and range (loop_rate.hpp), written there only.
ankle_library(ankle_config
  SOURCES src/geometry_toml.cpp
  PUBLIC_DEPS ankle_core ankle_safety ankle_device
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
