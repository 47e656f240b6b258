# server/clinic: the clinic records service, a room of its own beside the robot's: ankle_clinic
# (the PostgreSQL schema's migrations, the writer of one sample exactly once, the service's
# queue and threads, its configuration) and the `ankle-records` executable (docs/clinic.md).
# It reads DDS through ankle_dds's subscriber only (no Fast DDS type here) and PostgreSQL
# through Debian's libpqxx.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
# libpqxx's headers are not ours: warnings in them are not this tree's errors.
get_target_property(_pqxx_includes PkgConfig::PQXX INTERFACE_INCLUDE_DIRECTORIES)
if(_pqxx_includes)
  set_target_properties(PkgConfig::PQXX PROPERTIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES
                                                   "${_pqxx_includes}")
endif()

add_library(ankle_clinic STATIC src/schema.cpp src/records_writer.cpp src/records_config.cpp
                                src/records_service.cpp src/live_states.cpp
                                src/clinic_view.cpp src/patient_merge.cpp src/clinic_patients.cpp
                                src/same_person.cpp src/session_notes.cpp
                                src/clinic_history.cpp src/clinic_fhir.cpp)
target_include_directories(ankle_clinic PUBLIC include PRIVATE src)
target_link_libraries(ankle_clinic PUBLIC ankle_dds PkgConfig::PQXX nlohmann_json::nlohmann_json
                                   PRIVATE ankle_api ankle_config ankle_http ankle_store ankle_json
                                           tomlplusplus::tomlplusplus Threads::Threads
                                           ankle_warnings)

add_executable(ankle-records src/main.cpp)
target_link_libraries(ankle-records PRIVATE ankle_clinic CLI11::CLI11 ankle_warnings)
