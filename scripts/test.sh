#!/usr/bin/env bash
# Installs what is needed, builds, and runs the whole test suite under ctest
# (unit, integration, CLI, format check, sanitizer builds, benchmark smoke runs).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
scripts/build.sh
cd build
# ctest's own closing line ("N% tests passed, N tests failed out of M") ends the run.
ctest --output-on-failure --parallel "$(nproc)" --timeout 600
