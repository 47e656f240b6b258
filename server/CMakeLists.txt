# server: the daemon's configuration, the JSON edge of the API, the real-time helpers (and,
# later, the control loop, REST, WebSocket, persistence).
add_subdirectory(config)
add_subdirectory(json)
add_subdirectory(rt)
add_subdirectory(control)
