ankle_unit_test(test_ankled_run NO_ASAN
  SOURCES ankled_run_test.cpp
  DEPS ankle_can ankle_safety ankle_test_process nlohmann_json::nlohmann_json
  LABELS integration
  DEFINITIONS ANKLED_BIN="$<TARGET_FILE:ankled>")
add_dependencies(test_ankled_run ankled)
# The REST routes in-process (Api::handle on the simulated device, no HTTP), the router and the
# JSON input codecs. No ASan twin: ankle_api has none to link.
ankle_unit_test(test_api_routes NO_ASAN
  SOURCES api_routes_test.cpp device_body_test.cpp device_service_listeners_test.cpp
  DEPS ankle_api nlohmann_json::nlohmann_json)
target_include_directories(test_api_routes PRIVATE ${PROJECT_SOURCE_DIR}/server/api/src)
