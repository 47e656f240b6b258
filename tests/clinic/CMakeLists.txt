# The records service's own logic without PostgreSQL or DDS (the suites beside it, test_*.py,
# run the real processes: tests/CMakeLists.txt).
ankle_unit_test(test_clinic_live NO_ASAN
  SOURCES live_states_test.cpp
  DEPS ankle_clinic
  LABELS unit)
target_include_directories(test_clinic_live PRIVATE ${PROJECT_SOURCE_DIR}/server/clinic/src)
# The clinic's merge rule for a patient changed on several robots.
ankle_unit_test(test_patient_merge NO_ASAN
  SOURCES patient_merge_test.cpp
  DEPS ankle_clinic
  LABELS unit)
# A clinic patient's history cut to what fits one DDS sample (server/clinic/src/clinic_history).
ankle_unit_test(test_clinic_history NO_ASAN
  SOURCES clinic_history_test.cpp
  DEPS ankle_clinic
  LABELS unit)
target_include_directories(test_clinic_history PRIVATE ${PROJECT_SOURCE_DIR}/server/clinic/src)
