# core: kinematics, trajectories, metrics, fits. Pure computation: Eigen and the
# standard library only, no I/O.
ankle_library(ankle_core
  SOURCES
    src/active_motion.cpp
    src/active_program.cpp
    src/admittance.cpp
    src/assessment.cpp
    src/drive_fit.cpp
    src/geometry.cpp
    src/hlc.cpp
    src/interactive_motion.cpp
    src/kinematics.cpp
    src/limits.cpp
    src/low_pass.cpp
    src/metrics.cpp
    src/motion_series.cpp
    src/patient_torque.cpp
    src/plan.cpp
    src/profile.cpp
    src/transfer.cpp
  PUBLIC_DEPS Eigen3::Eigen)
