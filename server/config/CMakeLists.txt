# ankle_config: the device configuration file (TOML) to core types, with errors that
# name the file, position and key.
ankle_library(ankle_config
  SOURCES src/geometry_toml.cpp
  PUBLIC_DEPS ankle_core ankle_safety
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
