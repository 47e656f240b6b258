# Test support shared by the suites: allocation counting and child processes.
add_library(ankle_test_process STATIC support/process.cpp)
target_include_directories(ankle_test_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ankle_test_process PRIVATE ankle_warnings)
# The booted master with the simulator on simulated time (sources compiled into each test,
# so the sanitizer twins get sanitized copies).
set(ANKLE_SIM_RIG_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/support/sim_rig.cpp)

add_test(NAME format.clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format.sh
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(format.clang_format PROPERTIES LABELS "format")
# The sources changed since the last whole-tree pass (.ci/tidy-clean-at); `scripts/tidy.sh --all`
# checks everything and moves that baseline.
add_test(NAME lint.clang_tidy COMMAND ${PROJECT_SOURCE_DIR}/scripts/tidy.sh
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.clang_tidy PROPERTIES LABELS "lint" TIMEOUT 1200)

# Fuzzing the bus and trace decoders (clang's libFuzzer), bounded to 30 s.
find_program(ANKLE_CLANGXX clang++)
if(ANKLE_CLANGXX)
  add_test(NAME fuzz.decoders COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz.decoders PROPERTIES LABELS "fuzz" TIMEOUT 300 ENVIRONMENT "FUZZ_SECONDS=30")
  # The HTTP request path (router, tokens, JSON bodies, store, static files), 30 s; the first
  # run configures and builds its own clang tree (build/fuzz-http), hence the long timeout.
  add_test(NAME fuzz.http COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz-http.sh
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz.http PROPERTIES LABELS "fuzz" TIMEOUT 1800 ENVIRONMENT "FUZZ_SECONDS=30")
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
add_subdirectory(interop)

# Black-box tests (pytest, Debian's python3-requests and python3-websocket) of real ankled,
# ankle-sim and ankle-dds-logger processes: REST, WebSocket, TLS, recovery, configuration, DDS
# and the nodes' reaction to a lost master, inside a private loopback-only network namespace
# (docs/dds.md).
add_test(NAME api.pytest
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          # pytest makes these globs absolute from the working directory: give whole paths.
          --ignore-glob=${PROJECT_SOURCE_DIR}/tests/api/test_adversarial*
          --ignore-glob=${PROJECT_SOURCE_DIR}/tests/api/test_contract*
          --ignore-glob=${PROJECT_SOURCE_DIR}/tests/api/test_client_example*
          ${PROJECT_SOURCE_DIR}/tests/api)
# Alone on the machine, as the adversarial, web and vcan suites: they measure reaction times
# (the nodes' 150 ms, the e-stop's 50 ms) that a parallel clang-tidy or fuzzer would distort.
set_tests_properties(api.pytest PROPERTIES LABELS "integration;api" TIMEOUT 900 RUN_SERIAL TRUE
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# The REST contract (docs/api.md): every route, status and field the suite meets checked against
# docs/openapi.json, every WebSocket message against docs/ws-schema.json (tests/api/contract.py
# does it for every response of api.pytest and adversarial.api too; this suite also checks the
# documents themselves and that each documented operation is met), and the docs/api.md client
# example run as it is written.
add_test(NAME api.contract
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_contract.py)
set_tests_properties(api.contract PROPERTIES LABELS "integration;api" TIMEOUT 600
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")
add_test(NAME api.client_example
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_client_example.py)
set_tests_properties(api.client_example PROPERTIES LABELS "integration;api" TIMEOUT 300
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")
# Redocly's linter (npm, package-lock.json; redocly.yaml): zero errors and zero warnings.
add_test(NAME api.openapi_lint
  COMMAND npx --no-install redocly lint docs/openapi.json --format=summary
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(api.openapi_lint PROPERTIES LABELS "api;lint" TIMEOUT 300
  FAIL_REGULAR_EXPRESSION "You have [0-9]+ warning")
# The adversarial suite (docs/security.md): races, bombs, limits, dead-man gaps, a full disk
# (a tmpfs in ankled's own mount namespace), 50 kill -9 at random moments, accounts and the audit log.
add_test(NAME adversarial.api
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/api/test_adversarial.py)
set_tests_properties(adversarial.api PROPERTIES LABELS "integration;adversarial" TIMEOUT 900
  RUN_SERIAL TRUE ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")

# The HTTP layer attacked (docs/security.md): e-stop latency under slowloris, a flood and
# heavy work, connection limits and deadlines, log forging, Host headers. Loads bounded in count and time.
add_test(NAME adversarial.http
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          -s ${PROJECT_SOURCE_DIR}/tests/api/test_adversarial_http.py)
set_tests_properties(adversarial.http PROPERTIES LABELS "integration;adversarial" TIMEOUT 600
  RUN_SERIAL TRUE ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>")

# The tablet UI in Debian's chromium, driven by playwright-core (npm, package-lock.json)
# against a real ankled; screenshots at both tablet sizes land in build/screenshots.
add_test(NAME web.playwright
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node ${PROJECT_SOURCE_DIR}/tests/web/ui_test.mjs)
set_tests_properties(web.playwright PROPERTIES LABELS "integration;web" TIMEOUT 600
  RUN_SERIAL TRUE ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/screenshots")

# The SocketCAN path on a real Linux CAN stack: Debian's kernel under qemu (TCG), vcan0, the
# host-built ankled and ankle-sim, can-utils' candump as the recorder (scripts/vcan-test.sh,
# docs/can.md). Fails, never skips, when qemu or the kernel package cannot be had. Alone on the
# machine: its timing is emulated, and other tests would take the CPU the guest needs.
add_test(NAME vcan.qemu COMMAND ${PROJECT_SOURCE_DIR}/scripts/vcan-test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(vcan.qemu PROPERTIES LABELS "vcan" TIMEOUT 180 RUN_SERIAL TRUE)

# The benchmarks must keep running; their figures are recorded in bench/README.md, not
# asserted here (a timed unit test would be flaky on a shared 2-core machine).
if(TARGET ankle-bench)
  add_test(NAME bench.smoke COMMAND ankle-bench --benchmark_min_time=0.001)
  set_tests_properties(bench.smoke PROPERTIES LABELS "bench")
endif()
if(TARGET ankle-dds-latency)
  add_test(NAME bench.dds_latency_smoke
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh $<TARGET_FILE:ankle-dds-latency> --seconds 1)
  set_tests_properties(bench.dds_latency_smoke PROPERTIES LABELS "bench")
endif()
if(TARGET ankle-loop-bench)
  add_test(NAME bench.loop_smoke COMMAND ankle-loop-bench --seconds 1)
  set_tests_properties(bench.loop_smoke PROPERTIES LABELS "bench")
endif()
