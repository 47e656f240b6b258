# server/daemon: `ankled` (main, `serve`, `run`, the DDS wiring). DeviceService lives in
# server/service (ankle_service), which ankle_api links.
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(SODIUM_D REQUIRED IMPORTED_TARGET libsodium)
find_package(OpenSSL REQUIRED)

add_executable(ankled
  src/main.cpp src/run_command.cpp src/serve_command.cpp src/dds_setup.cpp)
target_include_directories(ankled PRIVATE src)
target_compile_definitions(ankled PRIVATE ANKLE_VERSION="${PROJECT_VERSION}")
target_link_libraries(ankled PRIVATE ankle_api ankle_http ankle_device ankle_cli ankle_config
                                     ankle_json ankle_store ankle_dds Boost::headers
                                     PkgConfig::SYSTEMD PkgConfig::SODIUM_D OpenSSL::SSL
                                     CLI11::CLI11 ankle_warnings)
# Every symbol bound at start-up (and the GOT read-only after): the loop's first call into
# libc or libstdc++ does not go through the dynamic loader (rt::lock_loop_memory).
target_link_options(ankled PRIVATE -Wl,-z,relro,-z,now)
