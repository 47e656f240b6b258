#!/usr/bin/env bash
# Runs clang-tidy (config: .clang-tidy) over the project's own sources.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/compile_commands.json ] || scripts/build.sh
git ls-files '*.cpp' | grep -v '^tests/\|^bench/' | xargs -r clang-tidy -p build --quiet
