# The HTTP request-path fuzzer (libFuzzer): configured by scripts/fuzz-http.sh in its own build
# tree with clang and -DANKLE_FUZZ=ON, since the main tree may be built with gcc.
add_executable(ankle-fuzz-http fuzz_http.cpp)
target_link_libraries(ankle-fuzz-http PRIVATE ankle_api ankle_warnings)
target_link_options(ankle-fuzz-http PRIVATE -fsanitize=fuzzer)
