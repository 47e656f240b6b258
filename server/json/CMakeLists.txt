# ankle_json: core types to the JSON of the public API (millimetres and degrees), shared by
# the CLI tools and the REST server so both speak the same documents.
ankle_library(ankle_json
  SOURCES src/core_json.cpp
  PUBLIC_DEPS ankle_core nlohmann_json::nlohmann_json)
