#!/usr/bin/env bash
# Builds the bus and trace decoders' libFuzzer target with clang (ASan+UBSan), the main tree's when
# clang built that tree, and runs it for a bounded time.
#   FUZZ_SECONDS (default 30) bounds the run; the corpus lives in build/fuzz/corpus.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-30}
out=build/fuzz
mkdir -p "$out/corpus"
if ! fuzzer=$(scripts/main-tree-target.sh ankle-fuzz-decoders); then
  fuzzer="$out/fuzz_decoders"
  clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
    -I drivers/can/include -I drivers/canopen/include \
    tests/fuzz/fuzz_decoders.cpp drivers/can/src/*.cpp drivers/canopen/src/sdo.cpp \
    drivers/canopen/src/services.cpp drivers/canopen/src/cia402.cpp \
    -pthread -o "$fuzzer"
fi
# Seeds: a candump line and a few wire frames, so the fuzzer starts from valid inputs.
printf '(1700000000.123456) can0 181#2700E8030000' > "$out/corpus/seed_candump"
printf '\x81\x01\x00\x00\x06\x00\x00\x00\x27\x00\xe8\x03\x00\x00\x00\x00' > "$out/corpus/seed_wire"
printf '\x43\x00\x10\x00\x92\x01\x02\x00' > "$out/corpus/seed_sdo"
"$fuzzer" -max_total_time="$seconds" -seed=1 -print_final_stats=1 -artifact_prefix="$out/" "$out/corpus" 2>&1 | tail -n 20
