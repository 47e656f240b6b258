# server/service: DeviceService (ankle_service), the loop's non-real-time side that the API and
# `ankled serve` use: the device stack and loop, commands and session start, the hub thread,
# the store sink, the notifier and the device status view.
ankle_library(ankle_service
  SOURCES src/device_service.cpp src/store_sink.cpp src/notifier.cpp src/device_report.cpp
    src/boot_refusal.cpp
  PUBLIC_DEPS ankle_device ankle_http ankle_json ankle_session ankle_store)
foreach(v ankle_service ankle_service_asan ankle_service_tsan)
  if(TARGET ${v})
    target_include_directories(${v} PRIVATE src)
  endif()
endforeach()
