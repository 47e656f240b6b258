# drivers: CAN transports, the CANopen master and device profiles, the simulated device.
add_subdirectory(can)
add_subdirectory(canopen)
add_subdirectory(sim)
