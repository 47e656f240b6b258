add_executable(ankle-sim main.cpp)
target_link_libraries(ankle-sim PRIVATE ankle_sim ankle_config CLI11::CLI11 ankle_warnings)
