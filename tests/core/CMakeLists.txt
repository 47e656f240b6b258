ankle_unit_test(test_kinematics
  SOURCES kinematics_test.cpp kinematics_fk_test.cpp limits_test.cpp planning_test.cpp assessment_test.cpp metrics_test.cpp drive_fit_test.cpp transfer_test.cpp patient_torque_test.cpp patient_torque_rest_test.cpp active_motion_test.cpp admittance_test.cpp hlc_test.cpp ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp
  DEPS ankle_core
  LABELS unit
  DEFINITIONS ANKLE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
