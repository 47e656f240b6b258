# ankled: the daemon. The device stack (bus, simulator, master, supervisor, engine) and the
# subcommands on top of it.
add_executable(ankled src/main.cpp src/device_stack.cpp src/run_command.cpp)
target_link_libraries(ankled PRIVATE ankle_control ankle_sim ankle_cli ankle_config ankle_json
                                     CLI11::CLI11 ankle_warnings)
