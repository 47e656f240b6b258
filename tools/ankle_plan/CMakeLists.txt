add_executable(ankle-plan main.cpp args.cpp)
target_link_libraries(ankle-plan PRIVATE ankle_core ankle_config ankle_json CLI11::CLI11 ankle_warnings)
