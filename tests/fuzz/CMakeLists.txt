# The fuzzers (libFuzzer). With clang (scripts/build.sh's choice) they link the sanitizer twins,
# which carry the coverage instrumentation (cmake/AnkleTargets.cmake). A tree built with gcc
# cannot: scripts/fuzz-http.sh then configures a clang tree of its own with -DANKLE_FUZZ=ON,
# where every target is instrumented, and scripts/fuzz.sh compiles the decoders' fuzzer itself.
function(ankle_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} ankle_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

if(ANKLE_FUZZ_IN_TREE)
  ankle_fuzzer(ankle-fuzz-http fuzz_http.cpp ankle_api_asan ankle_asan_flags)
  ankle_fuzzer(ankle-fuzz-decoders fuzz_decoders.cpp ankle_canopen_asan ankle_can_asan
               ankle_asan_flags)
else()
  ankle_fuzzer(ankle-fuzz-http fuzz_http.cpp ankle_api)
endif()
