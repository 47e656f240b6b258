# ankle_safety: the independent safety supervisor. Depends on core only.
ankle_library(ankle_safety
  SOURCES src/active_checks.cpp src/hazards.cpp src/homing_checks.cpp src/load_cell_checks.cpp
    src/supervisor.cpp
  PUBLIC_DEPS ankle_core)
