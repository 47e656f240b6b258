# The Debian package (label package; docs/install.md): made from this build tree (package.deb,
# the fixture of the others: the current version and the same tree as an older one), lintian
# clean, the unit's sandbox scored, installed into a fresh Debian root and run there as its
# unit would run it, and upgraded from the older version (its store's schema one version older:
# a real migration) with sessions in the database. The
# root is debootstrap's, made before ctest by scripts/test.sh (scripts/package-root.sh).
execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE ankle_deb_arch
                OUTPUT_STRIP_TRAILING_WHITESPACE)
set(ankle_deb ${CMAKE_BINARY_DIR}/ankled_${PROJECT_VERSION}-1_${ankle_deb_arch}.deb)
# "~" sorts before anything in a Debian version: X~older-1 is below X-1, whatever X is.
set(ankle_deb_older_version ${PROJECT_VERSION}~older)
set(ankle_deb_older_dir ${CMAKE_BINARY_DIR}/package-older)
set(ankle_deb_older ${ankle_deb_older_dir}/ankled_${ankle_deb_older_version}-1_${ankle_deb_arch}.deb)
set(here ${CMAKE_CURRENT_SOURCE_DIR})

add_test(NAME package.deb
  COMMAND sh -c "scripts/package.sh && scripts/package.sh --version ${ankle_deb_older_version} --previous-schema --output ${ankle_deb_older_dir}"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(package.deb PROPERTIES FIXTURES_SETUP ankle_deb TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE})

add_test(NAME package.lintian COMMAND lintian --fail-on error,warning ${ankle_deb})
set_tests_properties(package.lintian PROPERTIES FIXTURES_REQUIRED ankle_deb TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE})

add_test(NAME package.unit_security
  COMMAND ${here}/unit_security.sh ${PROJECT_SOURCE_DIR}/tools/ankled.service)

# The clinic records service's unit (server/clinic/ankle-records.service), by the same measure.
add_test(NAME package.records_unit_security
  COMMAND ${here}/unit_security.sh ${PROJECT_SOURCE_DIR}/server/clinic/ankle-records.service)

add_test(NAME package.install
  COMMAND ${here}/in_root.sh ${CMAKE_BINARY_DIR} ${here}/install_test.sh ${ankle_deb})
add_test(NAME package.upgrade
  COMMAND ${here}/in_root.sh ${CMAKE_BINARY_DIR} ${here}/upgrade_test.sh ${ankle_deb_older}
          ${ankle_deb})
# They mostly wait: on apt, on the simulated sessions' real time.
# Not beside the CAN rigs that trace the bus from the simulator's thread (bus_trace_timing:
# tests/interop): dpkg's writes stall that thread's trace writes.
set_tests_properties(package.install package.upgrade PROPERTIES FIXTURES_REQUIRED ankle_deb
  TIMEOUT 600 PROCESSORS ${ANKLE_SLOTS_WAITING} RESOURCE_LOCK bus_trace_timing)

set_tests_properties(package.deb package.lintian package.unit_security
  package.records_unit_security package.install
  package.upgrade PROPERTIES LABELS package)

# package.install and package.upgrade wait for package.deb and then join the CAN rigs' chain
# (bus_trace_timing, about 185 s: tests/interop/CMakeLists.txt): package.deb first, then them
# (ankle_test_costs, cmake/AnkleTargets.cmake).
ankle_test_costs(package.deb:215 package.install:185 package.upgrade:185)
