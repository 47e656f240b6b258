# Test support shared by the suites: allocation counting and child processes.
add_library(ankle_test_process STATIC support/process.cpp)
target_include_directories(ankle_test_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ankle_test_process PRIVATE ankle_warnings)
# The booted master with the simulator on simulated time (sources compiled into each test,
# so the sanitizer twins get sanitized copies).
set(ANKLE_SIM_RIG_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/support/sim_rig.cpp)

add_test(NAME format.clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(format.clang_format PROPERTIES LABELS "format" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
# The sources changed since the last whole-tree pass (.ci/tidy-clean-at), less those whose input
# already passed (a cache keyed by content); `scripts/tidy.py --all`
# checks everything and moves that baseline.
add_test(NAME lint.clang_tidy COMMAND ${PROJECT_SOURCE_DIR}/scripts/tidy.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.clang_tidy PROPERTIES LABELS "lint" TIMEOUT 1200
  PROCESSORS ${ANKLE_SLOTS_TWO_CORES} COST 300)

# The README's and docs/architecture.md's layout true to the tree: every file, folder, library
# and route they name exists (tests/docs/check_docs_truth.py).
add_test(NAME lint.docs_truth COMMAND ${PROJECT_SOURCE_DIR}/tests/docs/check_docs_truth.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.docs_truth PROPERTIES LABELS "lint" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
# The rooms keep their order (tests/docs/check_rooms.py): server/daemon only main, serve, run and
# the DDS wiring; no JSON in server/store's and server/dds's headers nor the DDS publisher; no
# include upward of the CMake link graph.
add_test(NAME lint.rooms COMMAND ${PROJECT_SOURCE_DIR}/tests/docs/check_rooms.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.rooms PROPERTIES LABELS "lint" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})

# Every file of code under 500 lines (tests/docs/check_file_sizes.py): split by concept first.
add_test(NAME lint.file_sizes COMMAND ${PROJECT_SOURCE_DIR}/tests/docs/check_file_sizes.py
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.file_sizes PROPERTIES LABELS "lint" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})

# Fuzzing the bus and trace decoders (clang's libFuzzer), bounded to 30 s.
find_program(ANKLE_CLANGXX clang++)
if(ANKLE_CLANGXX)
  add_test(NAME fuzz.decoders COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz.decoders PROPERTIES LABELS "fuzz" TIMEOUT 300 ENVIRONMENT "FUZZ_SECONDS=30"
    PROCESSORS ${ANKLE_SLOTS_ONE_CORE} COST 45)
  # The HTTP request path (router, tokens, JSON bodies, store, static files), 30 s. A gcc tree
  # cannot link the fuzzer: the first run then configures and builds a clang tree of its own
  # (build/fuzz-http, both cores), hence the long timeout.
  add_test(NAME fuzz.http COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz-http.sh
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(ANKLE_FUZZ_IN_TREE)
    set(slots ${ANKLE_SLOTS_ONE_CORE})
  else()
    set(slots ${ANKLE_SLOTS_TWO_CORES})
  endif()
  set_tests_properties(fuzz.http PROPERTIES LABELS "fuzz" TIMEOUT 1800 ENVIRONMENT "FUZZ_SECONDS=30"
    PROCESSORS ${slots} COST 60)
endif()

add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(safety)
add_subdirectory(rt)
add_subdirectory(control)
add_subdirectory(drivers)
add_subdirectory(tools)
add_subdirectory(daemon)
add_subdirectory(json)
add_subdirectory(session)
add_subdirectory(store)
add_subdirectory(dds)
add_subdirectory(clinic)
add_subdirectory(interop)
add_subdirectory(package)

# Black-box tests (pytest, Debian's python3-requests and python3-websocket) of real ankled,
# ankle-sim and ankle-dds-logger processes: REST, WebSocket, TLS, recovery, configuration, DDS
# and the nodes' reaction to a lost master, inside a private loopback-only network namespace
# (docs/dds.md). One ctest test per file (api.rest for test_rest.py, ...), so that they overlap:
# each mostly waits on real time (sessions, homing, restarts), and what they time runs SCHED_FIFO
# (the nodes' 150 ms on the simulator's trace, the loop's heartbeat).
file(GLOB ANKLE_API_SUITES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/api/test_*.py)
list(FILTER ANKLE_API_SUITES EXCLUDE REGEX "/test_(adversarial|contract|client_example)[^/]*$")
foreach(suite IN LISTS ANKLE_API_SUITES)
  string(REGEX REPLACE "^.*/test_(.*)\\.py$" "\\1" name ${suite})
  add_test(NAME api.${name}
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
            ${suite})
  set_tests_properties(api.${name} PROPERTIES LABELS "integration;api" TIMEOUT 600
    PROCESSORS ${ANKLE_SLOTS_WAITING}
    ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
endforeach()
# The clinic records service (docs/clinic.md): real ankle-records, ankled and PostgreSQL
# processes (each module its own cluster, tests/clinic/pg.py), in a private loopback-only
# network namespace, one ctest test per file (clinic.schema for test_schema.py, ...).
file(GLOB ANKLE_CLINIC_SUITES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/clinic/test_*.py)
foreach(suite IN LISTS ANKLE_CLINIC_SUITES)
  string(REGEX REPLACE "^.*/test_(.*)\\.py$" "\\1" name ${suite})
  add_test(NAME clinic.${name}
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
            ${suite})
  set_tests_properties(clinic.${name} PROPERTIES LABELS "integration;clinic" TIMEOUT 600
    PROCESSORS ${ANKLE_SLOTS_WAITING}
    ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_RECORDS_BIN=$<TARGET_FILE:ankle-records>")
endforeach()
# The REST contract (docs/api.md): every route, status and field the suite meets checked against
# docs/openapi.json, every WebSocket message against docs/ws-schema.json (tests/api/contract.py
# does it for every response of the other api.* suites and adversarial.api too; this suite also checks the
# documents themselves and that each documented operation is met), and the docs/api.md client
# example run as it is written.
add_test(NAME api.contract
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_contract.py)
set_tests_properties(api.contract PROPERTIES LABELS "integration;api" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_WAITING}
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")
add_test(NAME api.client_example
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_client_example.py)
set_tests_properties(api.client_example PROPERTIES LABELS "integration;api" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_WAITING}
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")
# Redocly's linter (npm, package-lock.json; redocly.yaml): zero errors and zero warnings.
add_test(NAME api.openapi_lint
  COMMAND npx --no-install redocly lint docs/openapi.json --format=summary
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(api.openapi_lint PROPERTIES LABELS "api;lint" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE}
  FAIL_REGULAR_EXPRESSION "You have [0-9]+ warning")
# The adversarial suite (docs/security.md): races, bombs, limits, dead-man gaps, a full disk
# (a tmpfs in ankled's own mount namespace), accounts and the audit log; and 50 kill -9 at random
# moments (adversarial.kills).
add_test(NAME adversarial.api
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_adversarial.py)
add_test(NAME adversarial.kills
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_adversarial_kills.py)
# Like the api suites, they mostly wait (restarts, dead-man gaps, back-offs) and overlap.
set_tests_properties(adversarial.api adversarial.kills PROPERTIES LABELS "integration;adversarial"
  TIMEOUT 600 PROCESSORS ${ANKLE_SLOTS_WAITING} ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")

# The HTTP layer attacked (docs/security.md): e-stop latency under slowloris, a flood and
# heavy work, connection limits and deadlines, log forging, Host headers. Loads bounded in count and time.
# Alone on the machine, as the web and vcan suites: its floods take both cores and it times the
# e-stop's answer on the I/O thread, which another test's load would distort.
add_test(NAME adversarial.http
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          -s ${PROJECT_SOURCE_DIR}/tests/api/test_adversarial_http.py)
set_tests_properties(adversarial.http PROPERTIES LABELS "integration;adversarial" TIMEOUT 600
  RUN_SERIAL TRUE COST 35 ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")

# The tablet UI in Debian's chromium, driven by playwright-core (npm, package-lock.json)
# against a real ankled; screenshots at both tablet sizes land in build/screenshots.
add_test(NAME web.playwright
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/ui_test.mjs)
set_tests_properties(web.playwright PROPERTIES LABELS "integration;web" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# Issue 28's browser tests (tests/web/clinic_test.mjs: the truth about the robot, limits and
# their history), on an ankled and a browser of their own, so that neither suite nears its timeout.
add_test(NAME web.clinic
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/clinic_test.mjs)
set_tests_properties(web.clinic PROPERTIES LABELS "integration;web" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# Issue 28's records (tests/web/records_test.mjs: sides, the left/right comparison, the FHIR
# export button, the printed report), on an ankled and a browser of their own.
add_test(NAME web.records
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/records_test.mjs)
set_tests_properties(web.records PROPERTIES LABELS "integration;web" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# Active training on the tablet (tests/web/active_test.mjs: the mode picker, the live screens,
# the tracking game, the results, left/right and progress), on an ankled and a browser of their own.
add_test(NAME web.active
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/active_test.mjs)
set_tests_properties(web.active PROPERTIES LABELS "integration;web" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# The modes in which the patient moves the foot (tests/web/active_modes_test.mjs: push against
# resistance, guided with help as needed, active range: forms, live screens, results, History
# detail, active range in the strength tab), on an ankled and a browser of their own.
add_test(NAME web.active_modes
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/active_modes_test.mjs)
set_tests_properties(web.active_modes PROPERTIES LABELS "integration;web" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# Reset & home when the legs must find their home first (tests/web/homing_test.mjs: the dialog's
# words on the default device and on docs/examples/incremental-device.toml, GET /device's
# homing_needed, the refusal with the strap closed), on an ankled and a browser of their own.
add_test(NAME web.homing
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/homing_test.mjs)
set_tests_properties(web.homing PROPERTIES LABELS "integration;web" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# The clinic view's page on the records host (tests/web/clinic_view_test.mjs): PostgreSQL, two
# robots and ankle-records with the view (tests/web/clinic_stack.py), a browser logging in, a
# session seen live and in the day's list and the progress chart, a robot killed and shown
# offline since; robot B's tablet showing robot A's session in the patient's History and on its
# progress chart. Bounded at 150 s by the test itself.
add_test(NAME web.clinic_view
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/clinic_view_test.mjs)
set_tests_properties(web.clinic_view PROPERTIES LABELS "integration;web;clinic" TIMEOUT 200
  PROCESSORS ${ANKLE_SLOTS_BROWSER} RESOURCE_LOCK browser ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_RECORDS_BIN=$<TARGET_FILE:ankle-records>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# The tablet UI's own functions under node, without a browser (node:test).
add_test(NAME web.csv COMMAND node --test ${PROJECT_SOURCE_DIR}/tests/web/csv_test.mjs
  ${PROJECT_SOURCE_DIR}/tests/web/words_num_test.mjs ${PROJECT_SOURCE_DIR}/tests/web/game_test.mjs)
set_tests_properties(web.csv PROPERTIES LABELS "unit;web" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})

# The SocketCAN path on a real Linux CAN stack: Debian's kernel under qemu (TCG), vcan0, the
# host-built ankled and ankle-sim, can-utils' candump as the recorder (scripts/vcan-test.sh,
# docs/can.md). Fails, never skips, when qemu or the kernel package cannot be had. Alone on the
# machine: its timing is emulated, and other tests would take the CPU the guest needs.
add_test(NAME vcan.qemu COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(vcan.qemu PROPERTIES LABELS "vcan" TIMEOUT 180 RUN_SERIAL TRUE COST 50)

# The benchmarks must keep running; their figures are recorded in bench/README.md, not
# asserted here (a timed unit test would be flaky on a shared 2-core machine).
if(TARGET ankle-bench)
  add_test(NAME bench.smoke COMMAND ankle-bench --benchmark_min_time=0.001)
  set_tests_properties(bench.smoke PROPERTIES LABELS "bench" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
endif()
if(TARGET ankle-dds-latency)
  add_test(NAME bench.dds_latency_smoke
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh $<TARGET_FILE:ankle-dds-latency> --seconds 1)
  set_tests_properties(bench.dds_latency_smoke PROPERTIES LABELS "bench"
    PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
endif()
if(TARGET ankle-loop-bench)
  add_test(NAME bench.loop_smoke COMMAND ankle-loop-bench --seconds 1)
  set_tests_properties(bench.loop_smoke PROPERTIES LABELS "bench" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
endif()
# Issue 27's numbers per mode (bench/active_figures.py): the control tests that assert them, their
# measured figures tabulated against the targets; fails on a figure missing or missed.
if(TARGET ankle-bench AND TARGET test_control)
  add_test(NAME bench.active_figures
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/active_figures.py --test-control $<TARGET_FILE:test_control>
            --bench $<TARGET_FILE:ankle-bench> --min-time 0.01 --smoke)
  set_tests_properties(bench.active_figures PROPERTIES LABELS "bench" PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
endif()
# The records service's scale driver, small (bench/records_scale.py): 5 robots for 20 s at a
# repetition a second against ankle-records and its own PostgreSQL; it fails on any record lost,
# duplicated or left unacknowledged (the lag is reported, not asserted).
if(TARGET ankle-records-load AND TARGET ankle-records)
  add_test(NAME bench.records_smoke
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3
            ${PROJECT_SOURCE_DIR}/bench/records_scale.py --robots 5 --seconds 20 --per-minute 60
            --repetitions 5 --check)
  set_tests_properties(bench.records_smoke PROPERTIES LABELS "bench;clinic" TIMEOUT 300
    PROCESSORS ${ANKLE_SLOTS_WAITING}
    ENVIRONMENT "ANKLE_BIN_DIR=$<TARGET_FILE_DIR:ankle-records>")
endif()

# The order a new machine starts this directory's long tests in (ankle_test_costs,
# cmake/AnkleTargets.cmake), from a run's seconds (bench/README.md, "The test suite's own time").
# The browser suites run one after another (the lock `browser`), 430 s together, the run's
# longest chain: each has the chain's seconds, so the chain starts first and runs beside the rest.
ankle_test_costs(
  web.clinic:430 web.playwright:430 web.records:430 web.active_modes:430 web.active:430
  web.clinic_view:430 web.homing:430
  clinic.outbox:167 api.active_adversarial:138 api.security_probe:106 adversarial.api:91
  adversarial.kills:84 clinic.records:77 api.http_probe_minute:65 api.dds:52 api.estop_lane:51)
