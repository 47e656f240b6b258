ankle_unit_test(test_safety
  SOURCES supervisor_test.cpp force_supervision_test.cpp active_supervision_test.cpp homing_supervision_test.cpp load_cell_stuck_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_safety
  LABELS unit)
