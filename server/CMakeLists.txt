# server: the daemon's configuration, the JSON edge of the API (and, later, REST,
# WebSocket, persistence).
add_subdirectory(config)
add_subdirectory(json)
