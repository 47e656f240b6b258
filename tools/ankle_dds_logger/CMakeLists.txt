# ankle-dds-logger: every sample of a domain's ankle_rehab topics as one JSON line, as a
# hospital logger would (docs/dds.md).
add_executable(ankle-dds-logger main.cpp)
target_link_libraries(ankle-dds-logger PRIVATE ankle_dds nlohmann_json::nlohmann_json CLI11::CLI11
                                               ankle_warnings)
