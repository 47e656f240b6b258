# server/api: the REST/WebSocket API on plain request values (api.cpp dispatches; src/ holds
# the router, one component per resource, the WebSocket hub, static files and the OpenAPI
# document compiled in), without Beast, so that the HTTP fuzzer (tests/fuzz) links it alone.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM_A REQUIRED IMPORTED_TARGET libsodium)

set(ANKLE_OPENAPI_FILE ${PROJECT_SOURCE_DIR}/docs/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ANKLE_OPENAPI_FILE})
file(READ ${ANKLE_OPENAPI_FILE} ANKLE_OPENAPI_HEX HEX)
# Each byte as a char literal ('\x7b'), so that bytes above 0x7f need no narrowing cast.
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," ANKLE_OPENAPI_BYTES "${ANKLE_OPENAPI_HEX}")
configure_file(src/openapi.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp @ONLY)

ankle_library(ankle_api
  SOURCES
    src/api.cpp src/router.cpp src/auth_routes.cpp src/device_routes.cpp
    src/patient_routes.cpp src/patient_clinic_routes.cpp src/plan_routes.cpp src/session_routes.cpp src/assessment_routes.cpp
    src/user_routes.cpp src/audit_routes.cpp src/fhir_routes.cpp src/clinic_history_routes.cpp src/goal_routes.cpp src/library_routes.cpp src/ws_routes.cpp src/ws_hub.cpp src/static_files.cpp
    src/device_json.cpp src/device_body.cpp src/notification_json.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp
  PUBLIC_DEPS ankle_service ankle_http ankle_json ankle_session ankle_store
  PRIVATE_DEPS PkgConfig::SODIUM_A)
foreach(v ankle_api ankle_api_asan ankle_api_tsan)
  if(TARGET ${v})
    target_include_directories(${v} PRIVATE src)
    target_compile_definitions(${v} PRIVATE ANKLE_VERSION="${PROJECT_VERSION}")
  endif()
endforeach()
