# Black-box tests of the command-line programs.
ankle_unit_test(test_ankle_plan_cli NO_ASAN
  SOURCES ankle_plan_cli_test.cpp
  DEPS ankle_test_process nlohmann_json::nlohmann_json
  LABELS cli
  DEFINITIONS ANKLE_PLAN_BIN="$<TARGET_FILE:ankle-plan>" ANKLE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
add_dependencies(test_ankle_plan_cli ankle-plan)
