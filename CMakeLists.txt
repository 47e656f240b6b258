# ankled: device server for the 3-UPRU/S parallel ankle rehabilitation robot.
cmake_minimum_required(VERSION 3.25)
project(ankle_rehab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(ANKLE_SANITIZE "Build the whole tree with ASan+UBSan" OFF)
option(ANKLE_SANITIZER_TESTS "Also build the unit tests (and the libraries they test) with ASan+UBSan, label 'asan'" ON)
option(ANKLE_BUILD_TESTS "Build the tests" ON)
option(ANKLE_BUILD_BENCH "Build ankle-bench (Google Benchmark)" ON)
option(ANKLE_FUZZ "Build the HTTP fuzzer (clang with -fsanitize=fuzzer-no-link; scripts/fuzz-http.sh)" OFF)

include(GNUInstallDirs)
include(cmake/AnkleTargets.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

# Inner modules first: a module may only use what is already defined above it.
add_subdirectory(core)
add_subdirectory(safety)
add_subdirectory(drivers)
add_subdirectory(server)
add_subdirectory(tools)

if(ANKLE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

if(ANKLE_FUZZ OR ANKLE_FUZZ_IN_TREE)
  add_subdirectory(tests/fuzz)
endif()

include(cmake/Packaging.cmake)

if(ANKLE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
