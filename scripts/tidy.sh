#!/usr/bin/env bash
# Runs clang-tidy (config: .clang-tidy) over the project's own sources; also a ctest test.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/compile_commands.json ] || scripts/build.sh
files=$(git ls-files '*.cpp' 2>/dev/null | grep -v '^tests/\|^bench/' || true)
[ -n "$files" ] || files=$(find core drivers safety server tools -name '*.cpp')
out=$(mktemp)
status=0
# shellcheck disable=SC2086
echo "$files" | xargs -r -P "$(nproc)" -n 4 clang-tidy -p build --quiet >"$out" 2>&1 || status=$?
grep -v 'warnings generated' "$out" || true
rm -f "$out"
[ "$status" -eq 0 ] || { echo "tidy: clang-tidy found problems"; exit 1; }
echo "tidy: $(echo "$files" | wc -w) files clean"
