#!/usr/bin/env bash
# The kinematics benchmarks as ratios to the minimal reference IK (bench/reference_ik.hpp), for
# bench/README.md. RUNS runs of ankle-bench (default 3); in each, REPS short repetitions
# (default 20 × 0.05 s) of every benchmark interleaved at random, so that a burst of load on the
# shared machine falls on all benchmarks alike, and each benchmark's minimum CPU time, the least
# disturbed one. A ratio is always taken within one run; the table gives each run's and the
# worst, and the minimum time over the runs.
#   bench/kinematics_ratios.sh [path/to/ankle-bench]
set -euo pipefail
bench="${1:-$(dirname "$0")/../build/bin/ankle-bench}"
runs="${RUNS:-3}"
reps="${REPS:-20}"
min_time="${MIN_TIME:-0.05}"

out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for run in $(seq "$runs"); do
  "$bench" --benchmark_filter='^kinematics/' --benchmark_repetitions="$reps" \
    --benchmark_min_time="$min_time" --benchmark_enable_random_interleaving=true \
    --benchmark_report_aggregates_only=true --benchmark_format=json >"$out/$run.json" 2>/dev/null
done

jq -rs '
  def mins: [.benchmarks[] | select(.aggregate_name == "min")]
            | map({key: .run_name, value: {ns: .cpu_time, it: .newton_iterations}})
            | from_entries;
  def r2: . * 100 | round / 100;
  (map(mins)) as $runs
  | ["reference_ik", "ik_lengths", "ik", "ik_jacobian", "fk_warm", "fk_cold", "fk_capped"]
  | map("kinematics/" + .) as $names
  | "| benchmark | min CPU time (ns) | × reference IK, each run | worst | Newton iterations |",
    "|---|---|---|---|---|",
    ($names[] as $n
     | ($runs | map(.[$n].ns / .["kinematics/reference_ik"].ns)) as $ratios
     | "| `\($n)` | \($runs | map(.[$n].ns) | min * 10 | round / 10) "
       + "| \($ratios | map(r2 | tostring) | join(" / ")) | \($ratios | max | r2) "
       + "| \($runs[0][$n].it // "—" | if type == "number" then r2 else . end) |")
' "$out"/*.json
