#!/usr/bin/env bash
# The kinematics benchmarks as ratios to the minimal reference IK (bench/reference_ik.hpp), all
# from one run of ankle-bench: REPS repetitions (default 3) interleaved at random, so that a
# burst of load on a shared machine falls on every benchmark alike, and the minimum CPU time of
# each, the least disturbed one. Prints a Markdown table for bench/README.md.
#   bench/kinematics_ratios.sh [path/to/ankle-bench]
set -euo pipefail
bench="${1:-$(dirname "$0")/../build/bin/ankle-bench}"
reps="${REPS:-3}"

"$bench" --benchmark_filter='^kinematics/' --benchmark_repetitions="$reps" \
  --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true \
  --benchmark_format=json 2>/dev/null |
  jq -r '
    [.benchmarks[] | select(.aggregate_name == "min")] as $rows
    | ($rows[] | select(.run_name == "kinematics/reference_ik") | .cpu_time) as $ref
    | "| benchmark | min CPU time (ns) | × reference IK | Newton iterations |",
      "|---|---|---|---|",
      ($rows[]
       | "| `\(.run_name)` | \(.cpu_time * 10 | round / 10) | \(.cpu_time / $ref * 100 | round / 100) | \(.newton_iterations // "—") |")'
