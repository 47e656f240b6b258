# The DDS codec is a private header of server/dds over the generated types.
ankle_unit_test(test_dds_codec NO_ASAN
  SOURCES dds_codec_test.cpp ${PROJECT_SOURCE_DIR}/server/dds/src/sample_json.cpp
  DEPS ankle_dds_types ankle_records nlohmann_json::nlohmann_json
  LABELS unit)
target_include_directories(test_dds_codec PRIVATE ${PROJECT_SOURCE_DIR}/server/dds/src)
# The typed notifications to the IDL samples (server/dds/src/idl_mapping.cpp), every field.
ankle_unit_test(test_dds_mapping NO_ASAN
  SOURCES idl_mapping_test.cpp
  DEPS ankle_dds ankle_dds_types nlohmann_json::nlohmann_json
  LABELS unit)
target_include_directories(test_dds_mapping PRIVATE ${PROJECT_SOURCE_DIR}/server/dds/src)
# The files of a secured domain (scripts/dds-security-init.sh), checked with OpenSSL.
add_test(NAME dds.security_init COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_init_test.sh)
set_tests_properties(dds.security_init PROPERTIES LABELS "cli" TIMEOUT 120
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
# DDS Security end to end (docs/dds.md): a secured ankled, each role's subscribers, strangers,
# the Cyclone DDS subscriber with DDS Security on, the refusals, and the loopback capture read
# by tshark; in a private network namespace.
add_test(NAME dds.security
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/test_dds_security.py)
# Not beside the Cyclone interop runs: on 2 cores, three DDS suites at once starved the secure
# Cyclone participant's handshake once (no DeviceIdentity in 60 s; alone it takes ~1 s).
set_tests_properties(dds.security PROPERTIES LABELS "integration;interop" TIMEOUT 600
  RESOURCE_LOCK dds_handshakes PROCESSORS ${ANKLE_SLOTS_ONE_CORE} COST 40
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;CYCLONE_SUBSCRIBER=$<TARGET_FILE:ankle-cyclone-subscriber>")
# The robot's resend schedule of its outbox records (server/dds/src/resend_schedule.hpp).
ankle_unit_test(test_resend_schedule NO_ASAN
  SOURCES resend_schedule_test.cpp
  LABELS unit)
target_include_directories(test_resend_schedule PRIVATE ${PROJECT_SOURCE_DIR}/server/dds/src)
