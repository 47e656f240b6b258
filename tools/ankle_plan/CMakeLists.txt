add_executable(ankle-plan main.cpp args.cpp plan_args.cpp samples_csv.cpp)
target_link_libraries(ankle-plan PRIVATE ankle_core ankle_config ankle_json CLI11::CLI11 ankle_warnings)
