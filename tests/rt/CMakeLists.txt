ankle_unit_test(test_rt
  SOURCES rt_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_rt
  LABELS unit)
