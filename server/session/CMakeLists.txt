# server/session: the one consumer of the loop's rings (SessionMonitor over ring_reader.hpp),
# shared by the daemon (`ankled serve`: store, WebSocket hub, DDS) and `ankled run` (its
# report, DDS), so that both read the loop the same way and hand the same findings to their
# sinks (docs/architecture.md).
ankle_library(ankle_session
  SOURCES src/session_monitor.cpp src/session_summary.cpp
  PUBLIC_DEPS ankle_recording ankle_control ankle_json)
