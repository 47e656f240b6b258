ankle_unit_test(test_rt
  SOURCES rt_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_rt
  LABELS unit)
ankle_unit_test(test_rt_threads NO_ASAN
  SOURCES rt_threads_test.cpp
  DEPS ankle_rt
  LABELS unit)
ankle_tsan_test(test_rt_threads_tsan
  SOURCES rt_threads_test.cpp
  DEPS ankle_rt
  LABELS unit)
