# tools: command-line programs for planning, simulation and commissioning.
add_subdirectory(ankle_plan)
add_subdirectory(ankle_sim)
add_subdirectory(ankle_dds_logger)
