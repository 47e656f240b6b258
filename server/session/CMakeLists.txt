# The non-real-time side of the control loop (docs/architecture.md), shared by the daemon
# (`ankled serve`: store, WebSocket hub, DDS) and `ankled run` (its report, DDS):
#   ankle_recording: a session's telemetry into per-repetition reports (SessionRecorder) and
#     the telemetry CSV; it allocates, so it lives outside server/control, which is real time;
#   ankle_session: the reading of the loop's rings (ring_reader.hpp), so that both read the
#     loop the same way.
ankle_library(ankle_recording
  SOURCES src/session_recorder.cpp src/telemetry_csv.cpp
  PUBLIC_DEPS ankle_control ankle_core)
add_library(ankle_session INTERFACE)
target_include_directories(ankle_session INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ankle_session INTERFACE ankle_recording ankle_control ankle_json)
