# server/daemon: `ankled` (main, `serve`, `run`, the DDS wiring). DeviceService lives in
# server/service (ankle_service), which ankle_api links.
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(SODIUM_D REQUIRED IMPORTED_TARGET libsodium)
find_package(OpenSSL REQUIRED)

# ankled-previous-schema: the same program with the store's schema one version older (all but
# the last migration, store_schema.cpp), linked from the same objects but that one: the
# upgrade test's older package (tests/package, scripts/package.sh --previous-schema). Built
# only when asked for.
add_library(ankle_store_schema_previous OBJECT ${PROJECT_SOURCE_DIR}/server/store/src/store_schema.cpp)
target_compile_definitions(ankle_store_schema_previous PRIVATE ANKLE_STORE_PREVIOUS_SCHEMA)
target_include_directories(ankle_store_schema_previous PRIVATE ${PROJECT_SOURCE_DIR}/server/store/src)
target_link_libraries(ankle_store_schema_previous PRIVATE ankle_store ankle_warnings)
set_target_properties(ankle_store_schema_previous PROPERTIES EXCLUDE_FROM_ALL TRUE)

set(ankled_sources src/main.cpp src/run_command.cpp src/serve_command.cpp src/dds_setup.cpp)
add_executable(ankled ${ankled_sources})
# Its kMigrations comes first, so the linker takes no store_schema.o from ankle_store's archive.
add_executable(ankled-previous-schema ${ankled_sources}
                                      $<TARGET_OBJECTS:ankle_store_schema_previous>)
set_target_properties(ankled-previous-schema PROPERTIES EXCLUDE_FROM_ALL TRUE)
foreach(t ankled ankled-previous-schema)
  target_include_directories(${t} PRIVATE src)
  target_compile_definitions(${t} PRIVATE ANKLE_VERSION="${PROJECT_VERSION}")
  target_link_libraries(${t} PRIVATE ankle_api ankle_http ankle_device ankle_cli ankle_config
                                     ankle_json ankle_store ankle_dds Boost::headers
                                     PkgConfig::SYSTEMD PkgConfig::SODIUM_D OpenSSL::SSL
                                     CLI11::CLI11 ankle_warnings)
  # Every symbol bound at start-up (and the GOT read-only after): the loop's first call into
  # libc or libstdc++ does not go through the dynamic loader (rt::lock_loop_memory).
  target_link_options(${t} PRIVATE -Wl,-z,relro,-z,now)
endforeach()
