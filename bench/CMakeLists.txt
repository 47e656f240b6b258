# ankle-bench: every benchmark of the project in one Google Benchmark executable.
# Benchmark names start with their module: kinematics/..., planning/..., ...
add_executable(ankle-bench bench_active.cpp bench_can.cpp bench_kinematics.cpp bench_planning.cpp)
target_link_libraries(ankle-bench PRIVATE ankle_core ankle_can benchmark::benchmark benchmark::benchmark_main ankle_warnings)

# ankle-loop-bench: the control loop's jitter under load (a driver, not Google Benchmark:
# it measures one long run of the real thread). Figures in bench/README.md.
add_executable(ankle-loop-bench loop_jitter.cpp)
target_link_libraries(ankle-loop-bench PRIVATE ankle_device ankle_json CLI11::CLI11
                                               ankle_warnings)

# ankle-ws-latency: telemetry latency from sample to WebSocket client (a driver, used by
# bench/http_load.sh). Beast is compiled here and in the daemon's http_server.cpp only.
find_package(Boost 1.74 REQUIRED)
add_executable(ankle-ws-latency ws_latency.cpp)
target_link_libraries(ankle-ws-latency PRIVATE Boost::headers nlohmann_json::nlohmann_json
                                               CLI11::CLI11 ankle_warnings)

# ankle-login-flood: the controlling tablet's keep-alive round trip while threads flood the
# login (a driver, used by bench/login_flood.sh).
add_executable(ankle-login-flood login_flood.cpp)
target_link_libraries(ankle-login-flood PRIVATE Boost::headers nlohmann_json::nlohmann_json
                                                CLI11::CLI11 ankle_warnings)

# ankle-dds-latency: DDS telemetry publish-to-receive latency on the loopback profile (a
# driver; run in a private network namespace, figures in bench/README.md).
add_executable(ankle-dds-latency dds_latency.cpp)
target_link_libraries(ankle-dds-latency PRIVATE ankle_dds nlohmann_json::nlohmann_json CLI11::CLI11
                                                ankle_warnings)

# ankle-records-load: robots (the real DDS publisher, one participant each, an outbox in
# memory) for the records service's scale benchmark (a driver, run by bench/records_scale.py;
# figures in bench/README.md).
add_executable(ankle-records-load records_load.cpp)
target_link_libraries(ankle-records-load PRIVATE ankle_dds nlohmann_json::nlohmann_json
                                                 CLI11::CLI11 ankle_warnings)
