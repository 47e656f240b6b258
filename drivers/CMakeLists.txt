# drivers: CAN transports (and, next, the CANopen master, CiA 402/401 devices, simulator).
add_subdirectory(can)
