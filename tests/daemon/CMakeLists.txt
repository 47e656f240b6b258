ankle_unit_test(test_ankled_run NO_ASAN
  SOURCES ankled_run_test.cpp
  DEPS ankle_can ankle_test_process nlohmann_json::nlohmann_json
  LABELS integration
  DEFINITIONS ANKLED_BIN="$<TARGET_FILE:ankled>")
add_dependencies(test_ankled_run ankled)
