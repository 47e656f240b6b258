ankle_unit_test(test_control
  SOURCES device_guard_test.cpp
  DEPS ankle_control ankle_sim
  LABELS integration)
