# ankle_dds: the DDS edge for hospital systems (docs/dds.md). The types are generated from
# idl/ankle_rehab.idl by fastddsgen at build time, into the build tree (nothing generated is
# committed), and compiled in a library of their own without the project's warnings, since
# the generated code is not ours. Only ankle_dds's sources include Fast DDS headers.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(ANKLE_IDL ${PROJECT_SOURCE_DIR}/idl/ankle_rehab.idl)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_files ${gen}/ankle_rehab.cxx ${gen}/ankle_rehab.h ${gen}/ankle_rehabPubSubTypes.cxx
              ${gen}/ankle_rehabPubSubTypes.h)
add_custom_command(
  OUTPUT ${gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}
  COMMAND ${FASTDDSGEN} -replace -d ${gen} ${ANKLE_IDL} > ${gen}/fastddsgen.log
  DEPENDS ${ANKLE_IDL}
  COMMENT "fastddsgen: idl/ankle_rehab.idl"
  VERBATIM)
add_library(ankle_dds_types STATIC ${gen}/ankle_rehab.cxx ${gen}/ankle_rehabPubSubTypes.cxx)
target_include_directories(ankle_dds_types SYSTEM PUBLIC ${gen})
target_link_libraries(ankle_dds_types PUBLIC fastrtps fastcdr)

find_package(OpenSSL REQUIRED)
# The publisher takes the typed notifications (ankle_session's notification.hpp) and maps them
# to the IDL types itself (src/idl_mapping.cpp); JSON is left only in the subscriber's output
# (src/codec.hpp, for ankle-dds-logger's lines).
add_library(ankle_dds STATIC src/participant.cpp src/publisher.cpp src/idl_mapping.cpp src/sample_json.cpp
                             src/subscriber.cpp src/security.cpp src/outbox_link.cpp
                             src/clinic_link.cpp
                             src/clinic_record.cpp)
target_include_directories(ankle_dds PUBLIC include PRIVATE src)
target_link_libraries(ankle_dds PUBLIC ankle_session
                                PRIVATE ankle_dds_types ankle_config ankle_warnings
                                        nlohmann_json::nlohmann_json Threads::Threads
                                        OpenSSL::Crypto)

