ankle_unit_test(test_config
  SOURCES geometry_toml_test.cpp daemon_config_test.cpp bus_config_test.cpp
  DEPS ankle_config
  LABELS unit
  DEFINITIONS ANKLE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
