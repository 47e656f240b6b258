# ankle_control: the control loop's per-cycle logic between the CANopen master and the safety
# supervisor.
ankle_library(ankle_control
  SOURCES src/device_guard.cpp src/session_engine.cpp src/session_recorder.cpp
    src/control_loop.cpp src/telemetry_csv.cpp
  PUBLIC_DEPS ankle_canopen ankle_safety ankle_core ankle_rt)
