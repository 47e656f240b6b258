# ankle-bench: every benchmark of the project in one Google Benchmark executable.
# Benchmark names start with their module: kinematics/..., planning/..., ...
add_executable(ankle-bench bench_can.cpp bench_kinematics.cpp bench_planning.cpp)
target_link_libraries(ankle-bench PRIVATE ankle_core ankle_can benchmark::benchmark benchmark::benchmark_main ankle_warnings)
