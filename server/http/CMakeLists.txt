# server/http: HTTP/1.1 and WebSocket on one port (Boost.Beast, compiled in http_server.cpp
# only), its connection registry, worker pools and sessions (private headers under src/), and
# the plain request/response values it hands the application (include/ankle/http/). No
# sanitizer twins: nothing under test links the Beast server, and compiling Beast twice more
# costs minutes; the API links this library for the value types alone.
find_package(Boost 1.74 REQUIRED)
find_package(OpenSSL REQUIRED)

add_library(ankle_http STATIC src/http_server.cpp)
target_include_directories(ankle_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE src)
target_link_libraries(ankle_http PUBLIC ankle_device PRIVATE Boost::headers OpenSSL::SSL
                                                             ankle_warnings)
