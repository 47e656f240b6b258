# server/device: the device stack (bus or simulator, master boot, supervisor, session engine),
# what drives its cycles (LoopDriver) and the log it writes the boot to; shared by ankled and
# the loop benchmark.
ankle_library(ankle_device
  SOURCES src/device_stack.cpp src/loop_driver.cpp src/log.cpp src/node_fields.cpp
  PUBLIC_DEPS ankle_control ankle_sim)
