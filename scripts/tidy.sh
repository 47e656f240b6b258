#!/usr/bin/env bash
# Runs clang-tidy (config: .clang-tidy) over the project's own sources; also a ctest test.
#   scripts/tidy.sh          the sources changed since the commit in .ci/tidy-clean-at (the last
#                            one the whole tree passed at), and every source that includes a
#                            changed header; the ctest test runs this
#   scripts/tidy.sh --all    the whole tree (about 8 min on 2 cores); on success it writes HEAD
#                            to .ci/tidy-clean-at (commit that to move the baseline)
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/compile_commands.json ] || scripts/build.sh
in_scope() { grep -E '^(core|drivers|safety|server|tools)/' | grep -v '^tests/\|^bench/' || true; }
all=$(git ls-files '*.cpp' 2>/dev/null | in_scope)
[ -n "$all" ] || all=$(find core drivers safety server tools -name '*.cpp')

mode=changed
[ "${1:-}" = "--all" ] && mode=all
base=$(cat .ci/tidy-clean-at 2>/dev/null || true)
if [ "$mode" = changed ] && { [ -z "$base" ] || ! git cat-file -e "$base^{commit}" 2>/dev/null; }; then
  echo "tidy: no usable baseline in .ci/tidy-clean-at: checking the whole tree"
  mode=all
fi
if [ "$mode" = all ]; then
  files=$all
else
  changed=$( { git diff --name-only "$base" -- ; git ls-files --others --exclude-standard; } | sort -u)
  files=$(echo "$changed" | grep '\.cpp$' | in_scope || true)
  # A changed header re-checks every source that includes it.
  for h in $(echo "$changed" | grep '\.hpp$' || true); do
    inc=${h#*/include/}
    [ "$inc" = "$h" ] && inc=$(basename "$h")
    files="$files
$(echo "$all" | xargs -r grep -l -F "$inc" 2>/dev/null || true)"
  done
  files=$(echo "$files" | grep -v '^$' | sort -u | while read -r f; do [ -f "$f" ] && echo "$f"; done || true)
  echo "tidy: $(echo "$files" | grep -c . || true) of $(echo "$all" | wc -w) sources changed since ${base:0:12}"
fi
out=$(mktemp)
status=0
if [ -n "$files" ]; then
  # shellcheck disable=SC2086
  echo "$files" | xargs -r -P "$(nproc)" -n 2 clang-tidy -p build --quiet >"$out" 2>&1 || status=$?
fi
grep -v 'warnings generated' "$out" || true
rm -f "$out"
[ "$status" -eq 0 ] || { echo "tidy: clang-tidy found problems"; exit 1; }
echo "tidy: $(echo "$files" | grep -c . || true) files clean"
if [ "$mode" = all ] && [ "${1:-}" = "--all" ]; then
  git rev-parse HEAD >.ci/tidy-clean-at
  echo "tidy: baseline moved to $(cat .ci/tidy-clean-at) (.ci/tidy-clean-at)"
fi
