# ankle_session: the non-real-time side of the control loop's rings, shared by the daemon
# (`ankled serve`: store, WebSocket hub, DDS) and `ankled run` (its report, DDS), so that both
# read the loop the same way.
add_library(ankle_session INTERFACE)
target_include_directories(ankle_session INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ankle_session INTERFACE ankle_control ankle_json)
