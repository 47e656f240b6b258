ankle_unit_test(test_control
  SOURCES device_guard_test.cpp session_engine_test.cpp engine_homing_test.cpp assessment_engine_test.cpp active_engine_test.cpp active_pushing_test.cpp active_rest_test.cpp admittance_engine_test.cpp admittance_safety_test.cpp active_late_feedback_test.cpp active_rom_return_test.cpp active_limit_recovery_test.cpp active_adversarial_test.cpp engine_recovery_test.cpp control_loop_test.cpp speed_measurement_test.cpp force_guard_test.cpp ${ANKLE_SIM_RIG_SOURCES}
    ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_control ankle_recording ankle_sim
  LABELS integration)
