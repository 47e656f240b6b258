# ankle_device: the device stack (bus or simulator, master boot, supervisor, session engine),
# shared by ankled and the loop benchmark. ankled: the daemon and its subcommands.
ankle_library(ankle_device
  SOURCES src/device_stack.cpp
  PUBLIC_DEPS ankle_control ankle_sim)
add_executable(ankled src/main.cpp src/run_command.cpp)
target_link_libraries(ankled PRIVATE ankle_device ankle_cli ankle_config ankle_json CLI11::CLI11
                                     ankle_warnings)
