# The non-real-time side of the control loop (docs/architecture.md), shared by the daemon
# (`ankled serve`: store, WebSocket hub, DDS) and `ankled run` (its report, DDS):
#   ankle_recording: a session's telemetry into per-repetition reports (SessionRecorder) and
#     the telemetry CSV; it allocates, so it lives outside server/control, which is real time;
#   ankle_session: the one consumer of the loop's rings (SessionMonitor over ring_reader.hpp),
#     so that both read the loop the same way and hand the same findings to their sinks.
ankle_library(ankle_recording
  SOURCES src/session_recorder.cpp src/telemetry_csv.cpp
  PUBLIC_DEPS ankle_control ankle_core)
ankle_library(ankle_session
  SOURCES src/session_monitor.cpp
  PUBLIC_DEPS ankle_recording ankle_control ankle_json)
