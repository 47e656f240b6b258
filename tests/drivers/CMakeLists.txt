ankle_unit_test(test_can
  SOURCES can_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_can
  LABELS unit)
ankle_unit_test(test_canopen
  SOURCES canopen_test.cpp
  DEPS ankle_canopen ankle_sim
  LABELS integration)
