# server/records: ankle_records, the types of the store's records (include/ankle/records/
# records.hpp, namespace ankle::store), header-only, a room of their own so that the JSON
# module maps them without depending on the store, which stores them as that module's
# documents: store -> json -> records, one way. Defined before server/json (and with sanitizer
# twins, as ankle_library's are) so that every variant of the JSON module finds its own.
set(_ankle_records_variants "")
if(ANKLE_SANITIZER_TESTS)
  set(_ankle_records_variants _asan _tsan)
endif()
foreach(suffix IN ITEMS "" ${_ankle_records_variants})
  add_library(ankle_records${suffix} INTERFACE)
  target_include_directories(ankle_records${suffix} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  if(suffix STREQUAL "")
    target_link_libraries(ankle_records INTERFACE ankle_core ankle_control ankle_recording)
  else()
    target_link_libraries(ankle_records${suffix}
      INTERFACE ankle_core${suffix} ankle_control${suffix} ankle_recording${suffix})
  endif()
endforeach()
