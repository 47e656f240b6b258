ankle_unit_test(test_json
  SOURCES json_input_test.cpp fhir_kinds_test.cpp
  DEPS ankle_json
  LABELS unit)
