#!/usr/bin/env bash
# Builds the HTTP request-path fuzzer (tests/fuzz/fuzz_http.cpp: router, tokens, JSON bodies,
# store, static files) with clang, libFuzzer and ASan+UBSan, and runs it: the main tree's target
# when clang built that tree, else in a clang tree of its own (build/fuzz-http).
#   FUZZ_SECONDS (default 30) bounds the run; FUZZ_RUNS, when set, runs that many inputs instead.
#   FUZZ_MAX_LEN (default 1024) bounds an input: JSON nested deeper than that meets the API's
#   depth limit (tests/json/json_input_test.cpp), not what this run is for.
# The corpus lives in build/fuzz-http/corpus; crashes are written to build/fuzz-http/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-30}
max_len=${FUZZ_MAX_LEN:-1024}
out=build/fuzz-http
if ! fuzzer=$(scripts/main-tree-target.sh ankle-fuzz-http); then
  # A gcc tree cannot link libFuzzer's instrumentation: a clang tree of its own.
  flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
  if [ ! -f "$out/build.ninja" ]; then
    cmake -S . -B "$out" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_COMPILER_LAUNCHER="$(command -v ccache || true)" -DCMAKE_CXX_FLAGS="$flags" \
      -DANKLE_FUZZ=ON -DANKLE_BUILD_TESTS=OFF -DANKLE_BUILD_BENCH=OFF -DANKLE_SANITIZER_TESTS=OFF \
      >"$out.configure.log" 2>&1 || { cat "$out.configure.log"; exit 1; }
  fi
  cmake --build "$out" --target ankle-fuzz-http -j"${FUZZ_JOBS:-2}"
  fuzzer="$out/bin/ankle-fuzz-http"
fi
mkdir -p "$out/corpus"
cp tests/fuzz/http_seeds/* "$out/corpus/"
if [ -n "${FUZZ_RUNS:-}" ]; then limit=(-runs="$FUZZ_RUNS"); else limit=(-max_total_time="$seconds"); fi
# A unit that takes longer than -timeout seconds is a finding too; 30 s, since the unit that
# (re)builds the world boots the simulated device (6 s here, 13 s on a loaded machine).
"$fuzzer" "${limit[@]}" -max_len="$max_len" -timeout=30 \
  -rss_limit_mb=4096 -seed=1 -print_final_stats=1 -dict=tests/fuzz/http.dict \
  -artifact_prefix="$out/" "$out/corpus" 2>&1 | grep -v '^#[0-9]*.*\(NEW\|REDUCE\|pulse\)' |
  grep -v '^    #[0-9]' | tail -n 30
exit "${PIPESTATUS[0]}"
