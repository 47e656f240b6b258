#!/usr/bin/env bash
# Configures and builds the one build tree (build/), using ccache when present. The tree is built
# with clang when it is installed (scripts/install-deps.sh installs it): it compiles this code in
# about two thirds of gcc's time, and its sanitizer twins then also serve the fuzzers
# (tests/fuzz), which a gcc tree builds a third time. CXX=g++ CC=gcc scripts/build.sh picks gcc.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-web-deps.sh

generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
compilers=()
if [ -z "${CXX:-}" ] && command -v clang++ >/dev/null && command -v clang >/dev/null; then
  compilers=(-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)
fi

if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build "${generator[@]}" "${launcher[@]}" "${compilers[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@"
fi
cmake --build build --parallel "$(nproc)"
