# ankle_rt: what crosses the real-time boundary (SPSC rings) and the real-time thread helpers.
ankle_library(ankle_rt
  SOURCES src/realtime.cpp
  PUBLIC_DEPS ankle_can Threads::Threads)
