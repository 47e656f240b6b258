ankle_unit_test(test_can
  SOURCES can_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_can
  LABELS unit)
