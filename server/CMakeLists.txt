# server: the daemon `ankled` and its parts: configuration, command-line helpers, the
# real-time helpers, the control loop, a session's recording (recording), the JSON edge of the
# API, the reading of the loop's rings (session), persistence, DDS, the device stack (device),
# the HTTP server (http) and the REST/WebSocket API (api). daemon comes before api while it
# still holds DeviceService, which the API uses (an inner module must be defined before a
# library that links it, for the sanitizer twins); ankled, defined there, links ankle_api by
# name.
add_subdirectory(cli)
add_subdirectory(rt)
add_subdirectory(control)
add_subdirectory(recording)
include(store/records.cmake)
add_subdirectory(json)
add_subdirectory(session)
add_subdirectory(store)
add_subdirectory(dds)
add_subdirectory(device)
add_subdirectory(config)
add_subdirectory(http)
add_subdirectory(daemon)
add_subdirectory(api)
