# ankle_sim: the simulated device (drives, I/O node, mechanism, patient, faults) that answers
# on the bus like the hardware.
ankle_library(ankle_sim
  SOURCES
    src/faults.cpp
    src/object_dictionary.cpp
    src/sim_device.cpp
    src/sim_drive.cpp
    src/sim_node.cpp
    src/sim_pdo.cpp
    src/sim_sdo.cpp
    src/sim_runner.cpp
  PUBLIC_DEPS ankle_canopen ankle_core)
