#!/usr/bin/env bash
# scripts/main-tree-target.sh TARGET: when the main build tree (build/) defines the executable
# TARGET, brings it up to date and prints its path; else exits 1 quietly. The fuzz scripts use it:
# a clang tree builds the fuzzers itself (tests/fuzz/CMakeLists.txt), a gcc tree does not.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/build.ninja ] || exit 1
# Read whole before grep: with pipefail, grep -q's early exit would fail ninja's write.
targets=$(ninja -C build -t targets all 2>/dev/null || true)
grep -q "^bin/$1:" <<<"$targets" || exit 1
cmake --build build --target "$1" >&2
echo "build/bin/$1"
