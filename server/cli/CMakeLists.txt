# ankle_cli: strict command-line value parsing and the plan options shared by the programs
# (ankle-plan, ankled run).
ankle_library(ankle_cli
  SOURCES src/args.cpp src/plan_args.cpp
  PUBLIC_DEPS ankle_core CLI11::CLI11)
