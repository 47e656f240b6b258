# core: kinematics, trajectories, metrics, fits. Pure computation: Eigen and the
# standard library only, no I/O.
ankle_library(ankle_core
  SOURCES
    src/geometry.cpp
    src/kinematics.cpp
    src/limits.cpp
  PUBLIC_DEPS Eigen3::Eigen)
