# Helpers that give every target the project's warnings, and that build unit
# tests (and the libraries under them) a second time with ASan+UBSan in the
# same build tree, so one ctest run covers both.

add_library(ankle_warnings INTERFACE)
target_compile_options(ankle_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Wunused
  -Woverloaded-virtual -Wdouble-promotion -Wformat=2 -Werror)

add_library(ankle_asan_flags INTERFACE)
target_compile_options(ankle_asan_flags INTERFACE
  -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -O1)
target_link_options(ankle_asan_flags INTERFACE -fsanitize=address,undefined)
# With clang the sanitizer twins also carry libFuzzer's coverage instrumentation, so that the
# fuzzers (tests/fuzz) link them instead of building the libraries a third time.
set(ANKLE_FUZZ_IN_TREE OFF)
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND ANKLE_SANITIZER_TESTS AND NOT ANKLE_SANITIZE)
  set(ANKLE_FUZZ_IN_TREE ON)
  target_compile_options(ankle_asan_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()

# ThreadSanitizer for the tests of what crosses threads (the loop's counters other threads read).
# Its library twins are built only when such a test needs them.
add_library(ankle_tsan_flags INTERFACE)
target_compile_options(ankle_tsan_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer -O1)
target_link_options(ankle_tsan_flags INTERFACE -fsanitize=thread)

if(ANKLE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  set(ANKLE_SANITIZER_TESTS OFF CACHE BOOL "" FORCE)
endif()

# ctest's slots are half a core: scripts/test.sh runs `ctest --parallel` with twice the cores. A
# test that keeps a core busy (the fuzzers, the package build) takes two slots, a black-box
# suite that mostly waits on real time takes one, and one that keeps both cores busy (clang-tidy,
# the HTTP fuzzer's build) takes four; the suites that time reactions run alone (RUN_SERIAL).
# Each GoogleTest case takes one: most take well under a second, and the runs in bench/README.md
# ("The test suite's own time") gave them one (gtest_discover_tests drops what follows its own
# WORKING_DIRECTORY keyword in PROPERTIES, so their PROCESSORS never applied).
# A browser suite (chromium and an ankled of its own) mostly waits too: web.clinic used 44 s of
# CPU in 215 s (bench/README.md), a fifth of a core, so it takes one slot and the lock `browser`
# (one at a time). With three slots ctest started it only once three were free, so the browser
# suites, 430 s one after another, ran at the end of the run beside little else.
set(ANKLE_SLOTS_BROWSER 1)
set(ANKLE_SLOTS_ONE_CORE 2)
set(ANKLE_SLOTS_TWO_CORES 4)
set(ANKLE_SLOTS_WAITING 1)

# ankle_test_costs(NAME:SECONDS ...): ctest's COST of the tests of the calling directory. On a
# new machine (no Testing/Temporary/CTestCostData.txt yet) ctest starts the tests in COST order,
# highest first, and a test that does not fit the free slots gives way to the next that does. A
# long test, or the first of a chain that a RESOURCE_LOCK or a fixture runs one after another,
# gets the seconds until that chain's end, so it starts at once instead of ending the run alone
# (bench/ctest_schedule.py replays a run's timings under these rules). A name not defined here
# (a suite left out of this build) is passed over.
function(ankle_test_costs)
  foreach(pair IN LISTS ARGN)
    string(REPLACE ":" ";" pair ${pair})
    list(GET pair 0 name)
    list(GET pair 1 seconds)
    if(TEST ${name})
      set_tests_properties(${name} PROPERTIES COST ${seconds})
    endif()
  endforeach()
endfunction()

# Maps a dependency list to its _asan (or _tsan: SUFFIX _tsan) variants where one exists.
function(_ankle_asan_deps out)
  cmake_parse_arguments(A "" "SUFFIX" "" ${ARGN})
  if(NOT A_SUFFIX)
    set(A_SUFFIX _asan)
  endif()
  set(result)
  foreach(dep IN LISTS A_UNPARSED_ARGUMENTS)
    if(TARGET ${dep}${A_SUFFIX})
      list(APPEND result ${dep}${A_SUFFIX})
    else()
      list(APPEND result ${dep})
    endif()
  endforeach()
  set(${out} ${result} PARENT_SCOPE)
endfunction()

# ankle_library(name SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Public headers live in <dir>/include.
function(ankle_library name)
  cmake_parse_arguments(A "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(variants ${name})
  if(ANKLE_SANITIZER_TESTS)
    list(APPEND variants ${name}_asan ${name}_tsan)
  endif()
  foreach(v IN LISTS variants)
    add_library(${v} STATIC ${A_SOURCES})
    target_include_directories(${v} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    if(v STREQUAL name)
      target_link_libraries(${v} PUBLIC ${A_PUBLIC_DEPS} PRIVATE ${A_PRIVATE_DEPS} ankle_warnings)
    else()
      string(REGEX MATCH "_[at]san$" suffix ${v})
      string(SUBSTRING ${suffix} 1 1 kind)
      _ankle_asan_deps(pub ${A_PUBLIC_DEPS} SUFFIX ${suffix})
      _ankle_asan_deps(priv ${A_PRIVATE_DEPS} SUFFIX ${suffix})
      target_link_libraries(${v} PUBLIC ${pub} ankle_${kind}san_flags PRIVATE ${priv} ankle_warnings)
      # Built only for what links them (the unit tests' ASan twins and the fuzzers the _asan
      # ones, the ThreadSanitizer tests the _tsan ones): a library that no such program links
      # is not compiled a second time for nothing (ankle_cli_asan was).
      set_target_properties(${v} PROPERTIES EXCLUDE_FROM_ALL TRUE)
    endif()
  endforeach()
endfunction()

# ankle_unit_test(name SOURCES ... DEPS ... [LABELS ...] [NO_ASAN])
# Registers each GoogleTest case with ctest; also an ASan+UBSan twin labelled 'asan'.
function(ankle_unit_test name)
  cmake_parse_arguments(A "NO_ASAN" "" "SOURCES;DEPS;LABELS;DEFINITIONS" ${ARGN})
  set(variants ${name})
  if(ANKLE_SANITIZER_TESTS AND NOT A_NO_ASAN)
    list(APPEND variants ${name}_asan)
  endif()
  foreach(v IN LISTS variants)
    add_executable(${v} ${A_SOURCES})
    set_target_properties(${v} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    target_compile_definitions(${v} PRIVATE ${A_DEFINITIONS})
    target_include_directories(${v} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    set(labels ${A_LABELS})
    if(v STREQUAL name)
      target_link_libraries(${v} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main ankle_warnings)
    else()
      _ankle_asan_deps(deps ${A_DEPS})
      target_link_libraries(${v} PRIVATE ${deps} ankle_asan_flags GTest::gtest GTest::gtest_main ankle_warnings)
      list(APPEND labels asan)
    endif()
    gtest_discover_tests(${v} TEST_PREFIX "${v}." DISCOVERY_MODE PRE_TEST
      PROPERTIES LABELS "${labels}" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  endforeach()
endfunction()

# ankle_tsan_test(name SOURCES ... DEPS ... [LABELS ...]): a GoogleTest binary built with
# ThreadSanitizer only (labelled 'tsan'); a reported race fails it.
function(ankle_tsan_test name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT ANKLE_SANITIZER_TESTS)
    return()
  endif()
  add_executable(${name} ${A_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  _ankle_asan_deps(deps ${A_DEPS} SUFFIX _tsan)
  target_link_libraries(${name} PRIVATE ${deps} ankle_tsan_flags GTest::gtest GTest::gtest_main
                                        ankle_warnings)
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS "${A_LABELS};tsan" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
               ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 exitcode=66"
               PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
endfunction()
