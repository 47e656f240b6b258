# The fuzzers (libFuzzer). With clang (scripts/build.sh's choice) they link the sanitizer twins,
# which carry the coverage instrumentation (cmake/AnkleTargets.cmake). A tree built with gcc
# cannot: scripts/fuzz-http.sh then configures a clang tree of its own with -DANKLE_FUZZ=ON,
# where every target is instrumented, and scripts/fuzz.sh compiles the decoders' fuzzer itself.
if(ANKLE_FUZZ_IN_TREE)
  set(ankle_fuzz_libs ankle_api_asan ankle_asan_flags)
else()
  set(ankle_fuzz_libs ankle_api)
endif()
add_executable(ankle-fuzz-http fuzz_http.cpp)
target_link_libraries(ankle-fuzz-http PRIVATE ${ankle_fuzz_libs} ankle_warnings)
target_link_options(ankle-fuzz-http PRIVATE -fsanitize=fuzzer)
set_target_properties(ankle-fuzz-http PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(ANKLE_FUZZ_IN_TREE)
  add_executable(ankle-fuzz-decoders fuzz_decoders.cpp)
  target_link_libraries(ankle-fuzz-decoders PRIVATE ankle_canopen_asan ankle_can_asan ankle_asan_flags
                                                    ankle_warnings)
  target_link_options(ankle-fuzz-decoders PRIVATE -fsanitize=fuzzer)
  set_target_properties(ankle-fuzz-decoders PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
