add_executable(ankle-plan main.cpp samples_csv.cpp)
target_link_libraries(ankle-plan PRIVATE ankle_core ankle_cli ankle_config ankle_json CLI11::CLI11 ankle_warnings)
