# tools: command-line programs for planning and commissioning.
add_subdirectory(ankle_plan)
