# server: the daemon `ankled` and its parts: configuration, command-line helpers, the
# real-time helpers, the control loop, the JSON edge of the API, the reading of the loop's
# rings (session), persistence, DDS.
add_subdirectory(cli)
add_subdirectory(config)
add_subdirectory(rt)
add_subdirectory(control)
include(store/records.cmake)
add_subdirectory(json)
add_subdirectory(session)
add_subdirectory(store)
add_subdirectory(dds)
add_subdirectory(daemon)
