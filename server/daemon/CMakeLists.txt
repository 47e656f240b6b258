# ankle_device: the device stack (bus or simulator, master boot, supervisor, session engine)
# and the log it writes the boot to, shared by ankled and the loop benchmark. ankled: the daemon, its HTTP/WebSocket API and
# subcommands. Boost.Beast is compiled in http_server.cpp only.
ankle_library(ankle_device
  SOURCES src/device_stack.cpp src/loop_driver.cpp src/log.cpp
  PUBLIC_DEPS ankle_control ankle_sim)

find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(SODIUM_D REQUIRED IMPORTED_TARGET libsodium)
find_package(OpenSSL REQUIRED)

set(ANKLE_OPENAPI_FILE ${PROJECT_SOURCE_DIR}/docs/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ANKLE_OPENAPI_FILE})
file(READ ${ANKLE_OPENAPI_FILE} ANKLE_OPENAPI_HEX HEX)
# Each byte as a char literal ('\x7b'), so that bytes above 0x7f need no narrowing cast.
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," ANKLE_OPENAPI_BYTES "${ANKLE_OPENAPI_HEX}")
configure_file(src/openapi.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp @ONLY)

# The REST/WebSocket API on plain request values, the device service and the log: what the
# daemon serves, without Beast, so that the HTTP fuzzer (tests/fuzz) links it alone. api.cpp
# dispatches; src/api/ holds the router and one component per resource.
ankle_library(ankle_api
  SOURCES
    src/api.cpp src/api/router.cpp src/api/auth_routes.cpp src/api/device_routes.cpp
    src/api/patient_routes.cpp src/api/plan_routes.cpp src/api/session_routes.cpp
    src/api/assessment_routes.cpp
    src/api/user_routes.cpp src/api/audit_routes.cpp src/api/ws_hub.cpp src/api/static_files.cpp
    src/api/device_json.cpp src/api/device_body.cpp
    src/device_service.cpp src/store_sink.cpp src/notifier.cpp src/device_report.cpp
    src/boot_refusal.cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp
  PUBLIC_DEPS ankle_device ankle_json ankle_session ankle_store
  PRIVATE_DEPS PkgConfig::SODIUM_D)
foreach(v ankle_api ankle_api_asan ankle_api_tsan)
  if(TARGET ${v})
    target_include_directories(${v} PRIVATE src)
    target_compile_definitions(${v} PRIVATE ANKLE_VERSION="${PROJECT_VERSION}")
  endif()
endforeach()

add_executable(ankled
  src/main.cpp src/run_command.cpp src/serve_command.cpp src/http_server.cpp src/dds_setup.cpp)
target_include_directories(ankled PRIVATE src include)
target_compile_definitions(ankled PRIVATE ANKLE_WEB_DIR="${PROJECT_SOURCE_DIR}/web"
                                          ANKLE_VERSION="${PROJECT_VERSION}")
target_link_libraries(ankled PRIVATE ankle_api ankle_device ankle_cli ankle_config ankle_json ankle_store
                                     ankle_dds Boost::headers PkgConfig::SYSTEMD PkgConfig::SODIUM_D
                                     OpenSSL::SSL CLI11::CLI11 ankle_warnings)
# Every symbol bound at start-up (and the GOT read-only after): the loop's first call into
# libc or libstdc++ does not go through the dynamic loader (rt::lock_loop_memory).
target_link_options(ankled PRIVATE -Wl,-z,relro,-z,now)
