# Interoperability with another DDS vendor (docs/dds.md): a subscriber written against
# Eclipse Cyclone DDS (Debian's cyclonedds-dev 0.10), its C types generated from the same
# idl/ankle_rehab.idl by Cyclone's idlc at build time, against a real ankled (Fast DDS) in a
# private network namespace. The generated code is Cyclone's, compiled without our warnings.
enable_language(C)
find_package(CycloneDDS 0.10 REQUIRED)

idlc_generate(TARGET ankle_cyclone_types FILES ${PROJECT_SOURCE_DIR}/idl/ankle_rehab.idl)
add_executable(ankle-cyclone-subscriber cyclone_subscriber.c)
set_target_properties(ankle-cyclone-subscriber PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_compile_options(ankle-cyclone-subscriber PRIVATE
  -Wall -Wextra -Wpedantic -Wshadow -Wformat=2 -Wdouble-promotion -Werror)
target_link_libraries(ankle-cyclone-subscriber PRIVATE ankle_cyclone_types CycloneDDS::ddsc m)

# The Fast DDS side on the loopback-only profile and on the network profile (multicast
# discovery, on the namespace's multicast-enabled loopback).
foreach(profile loopback network)
  add_test(NAME interop.cyclone_${profile}
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
            ${CMAKE_CURRENT_SOURCE_DIR}/test_cyclone.py)
  set_tests_properties(interop.cyclone_${profile} PROPERTIES LABELS "integration;interop"
    TIMEOUT 300 RESOURCE_LOCK dds_handshakes PROCESSORS ${ANKLE_SLOTS_ONE_CORE} COST 30
    ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;CYCLONE_SUBSCRIBER=$<TARGET_FILE:ankle-cyclone-subscriber>;ANKLE_DDS_PROFILE=ankle_${profile}")
endforeach()

# Peers nobody here wrote (docs/can.md, "Independent peers"): node-canopen (npm `canopen`,
# package-lock.json) on the udp: bus through a frame-only adapter (canopen/udp_bus.js), in a
# private loopback-only network namespace. ankle-udp-bus-peer is this project's own udp:
# transport as a command-line node, the other end of the adapter's byte-for-byte test.
add_executable(ankle-udp-bus-peer canopen/udp_peer.cpp)
set_target_properties(ankle-udp-bus-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_link_libraries(ankle-udp-bus-peer PRIVATE ankle_can ankle_warnings)

add_test(NAME interop.canopen_adapter
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh node --test ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_udp_bus.js)
set_tests_properties(interop.canopen_adapter PROPERTIES LABELS "interop;canopen" TIMEOUT 120
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE}
  ENVIRONMENT "UDP_PEER=$<TARGET_FILE:ankle-udp-bus-peer>")
# A node-canopen master checks each node ankle-sim simulates against CiA 301/402/401 and
# ../shared/canopen-expectations.md; passes only when every named check does.
add_test(NAME interop.canopen_conformance
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_conformance.py)
set_tests_properties(interop.canopen_conformance PROPERTIES LABELS "interop;canopen" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE}
  ENVIRONMENT "ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# The same master checks each simulated node against its own shipped EDS (drivers/sim/eds/),
# read by node-canopen's EDS parser: every entry's existence, type, access and default.
add_test(NAME interop.canopen_eds
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_eds_conformance.py)
set_tests_properties(interop.canopen_eds PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE}
  ENVIRONMENT "ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# The same master against the node-canopen drive (canopen/drive), a node written from CiA 402
# alone: the checks can all pass, and the drive the next test uses conforms.
add_test(NAME interop.canopen_conformance_drive
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_conformance_drive.py)
set_tests_properties(interop.canopen_conformance_drive PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
# ankled as the master of a node-canopen drive (node 2) beside ankle-sim's other nodes, over
# REST: a session completes with the conforming drive, its own default PDOs are switched off,
# and each drive that is wrong in one way is refused by name before anything moves.
add_test(NAME interop.canopen_drives
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_drives.py)
set_tests_properties(interop.canopen_drives PROPERTIES LABELS "interop;canopen" TIMEOUT 900
  PROCESSORS ${ANKLE_SLOTS_WAITING} RESOURCE_LOCK bus_trace_timing
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# A second device from its bus description alone (docs/examples/second-device.toml): ankled run
# completes a session on the simulator the same file configures, in process and over udp:.
add_test(NAME interop.bus_description
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_description.py)
set_tests_properties(interop.bus_description PROPERTIES LABELS "interop;canopen" TIMEOUT 600
  PROCESSORS ${ANKLE_SLOTS_WAITING} RESOURCE_LOCK bus_trace_timing
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# A session's candump trace as pcap (SocketCAN link type) through tshark's CANopen dissector:
# no malformed frame, no expert warning; one malformed frame added is caught.
add_test(NAME interop.canopen_tshark
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_tshark.py)
set_tests_properties(interop.canopen_tshark PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_WAITING} RESOURCE_LOCK bus_trace_timing
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# ankled as the master of node-canopen peers written from the profiles alone (canopen/
# peers-device.toml: CiA 402 drives from their own EDS without a manufacturer object, 819.2
# increments per mm, one leg inverted, the forces from a node-canopen CiA 404-like node), alone
# and mixed with ankle-sim's nodes, over REST: boot (every CiA 302 step on each peer), home, a
# session within the default device's pose error + 0.01 deg; a wrong description refused by name;
# incremental encoders (alone and mixed) homed by the master's CiA 402 homing (method 17) with the
# strap opened on command on ankle-sim's I/O node (--inject-stdin), then a session.
add_test(NAME interop.canopen_peers
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_peers.py)
set_tests_properties(interop.canopen_peers PROPERTIES LABELS "interop;canopen" TIMEOUT 900
  PROCESSORS ${ANKLE_SLOTS_WAITING} RESOURCE_LOCK bus_trace_timing
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# CiA 402 homing of those node-canopen drives by a node-canopen master (methods 17/18, 1/2,
# 35/37 on incremental encoders at a random zero; the absolute length within 0.05 mm after 17/18).
add_test(NAME interop.canopen_peer_homing
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_peer_homing.py)
set_tests_properties(interop.canopen_peer_homing PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE})
# Homing faults from ankle-sim's command line (--inject switch-broken / obstacle, with the strap
# open) on docs/examples/incremental-device.toml, ankled over REST in another process: a switch
# that never closes is homing_error naming the leg, method and node; an obstacle stops at
# homing's 100 N force limit.
add_test(NAME interop.homing_faults
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -s -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_homing_faults.py)
set_tests_properties(interop.homing_faults PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_WAITING}
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")
# A wrong bus description (one key wrong in turn, or half a description) refused by name by
# `ankled run` and `ankled` (serve), exit 2, before the master sends any frame on the bus.
add_test(NAME interop.bus_description_refused
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns.sh /usr/bin/python3 -m pytest -q -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/canopen/test_wrong_description.py)
set_tests_properties(interop.bus_description_refused PROPERTIES LABELS "interop;canopen" TIMEOUT 300
  PROCESSORS ${ANKLE_SLOTS_ONE_CORE}
  ENVIRONMENT "ANKLED_BIN=$<TARGET_FILE:ankled>;ANKLE_SIM_BIN=$<TARGET_FILE:ankle-sim>")

# The CAN rigs that trace the bus run one after another with the package's install and upgrade
# (the lock bus_trace_timing), about 185 s together: the chain's seconds as each one's COST
# (ankle_test_costs, cmake/AnkleTargets.cmake), so a new machine starts the chain first.
ankle_test_costs(interop.canopen_peers:185 interop.canopen_drives:185 interop.bus_description:185
  interop.canopen_tshark:185)
