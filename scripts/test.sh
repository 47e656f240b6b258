#!/usr/bin/env bash
# Installs what is needed, builds, and runs the whole test suite under ctest
# (unit, integration, CLI, format check, sanitizer builds, benchmark smoke runs).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
scripts/build.sh
cd build
# A ctest slot is half a core (cmake/AnkleTargets.cmake): the suites that mostly wait on real time
# take one, the tests that keep a core busy two. ctest's own closing line ("N% tests passed, N
# tests failed out of M") ends the run.
ctest --output-on-failure --parallel "$((2 * $(nproc)))" --timeout 600
