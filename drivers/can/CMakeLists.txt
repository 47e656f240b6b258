# ankle_can: frames, the SocketCAN wire layout, candump traces, bus load, transports.
ankle_library(ankle_can
  SOURCES
    src/bus_load.cpp
    src/candump.cpp
    src/frame.cpp
    src/inproc_bus.cpp
    src/socketcan.cpp
    src/transport.cpp
    src/udp_bus.cpp
  PUBLIC_DEPS Threads::Threads)
