#!/usr/bin/env python3
"""Issue 27's numbers per mode on the simulated device, as one table for bench/README.md.

Each figure is measured by the control test that asserts its target (tests/control/
active_engine_test.cpp, admittance_engine_test.cpp: the session engine on the simulated device,
through CAN, with the drives' position-loop stiffness and a scripted patient): the test records
it as a GoogleTest property (tests/control/figures.hpp), and this driver runs those tests with
--gtest_output=json, reads the properties, adds the admittance code's cost per cycle from
ankle-bench (bench/bench_active.cpp), and prints a Markdown table of measured against target.
Exits 1 when a figure is missing or misses its target. With --smoke (ctest's bench.active_figures)
the cost is reported but not judged: a time on a shared machine is the benchmark's to state, not a
test's to assert.

    python3 bench/active_figures.py [--build build] [--min-time 0.5] [--smoke]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

TESTS = [
    "ActiveResults.IsometricHoldsTheAngleAtA20NmPushAndMeasuresThePeakWithin5Percent",
    "ActiveResults.IsokineticKeepsTheSetSpeedWithin5PercentWhateverThePatientDoes",
    "AdmittanceEngine.IsotonicMovesAtTheVirtualDynamicsSpeedForThePushWithin10Percent",
    "AdmittanceEngine.AssistAsNeededWithNoEffortCompletesThePlanTrackingWithin1Degree",
    "AdmittanceEngine.AssistAsNeededReportsThePatientsShareWithin10PercentOfTheSimulated",
]

# (property, what it is, unit, target: the largest value that meets it)
FIGURES = [
    ("isometric_worst_angle_error_deg", "isometric: angle held at a 20 N·m push, worst departure", "°", 0.3),
    ("isometric_worst_peak_error_percent", "isometric: peak against the simulated patient's, worst", "%", 5.0),
    ("isokinetic_worst_stroke_speed_error_percent", "isokinetic: a stroke's mean speed against the set 20 °/s, worst", "%", 5.0),
    ("isokinetic_worst_cycle_speed_error_percent", "isokinetic: every cycle outside the ramps against 20 °/s, worst", "%", 5.0),
    ("isotonic_worst_speed_error_percent", "isotonic: speed against the virtual dynamics' prediction, worst", "%", 10.0),
    ("assist_no_effort_duration_over_plan", "assist-as-needed, no effort: time taken over the plan's duration", "×", 1.10),
    ("assist_no_effort_worst_tracking_error_deg", "assist-as-needed, no effort: tracking error, worst", "°", 1.0),
    ("assist_share_error_percent", "assist-as-needed with effort: the patient's share against the simulated", "%", 10.0),
]
COST_TARGET_NS = 20_000.0


def run_tests(binary):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "figures.json")
        done = subprocess.run([binary, "--gtest_filter=" + ":".join(TESTS), f"--gtest_output=json:{out}"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, timeout=300)
        if not os.path.exists(out):
            sys.exit(f"{binary} wrote no JSON (exit {done.returncode})")
        with open(out) as f:
            report = json.load(f)
    figures, failed = {}, []
    for suite in report["testsuites"]:
        for test in suite["testsuite"]:
            if test.get("failures"):
                failed.append(f'{suite["name"]}.{test["name"]}')
            for key, value in test.items():
                if key.startswith(("isometric_", "isokinetic_", "isotonic_", "assist_")):
                    figures[key] = float(value)
    return figures, failed


def run_cost(binary, min_time):
    done = subprocess.run([binary, "--benchmark_filter=active/", f"--benchmark_min_time={min_time}",
                           "--benchmark_format=json"], capture_output=True, text=True, timeout=300, check=True)
    return {b["name"]: b["cpu_time"] * {"ns": 1, "us": 1e3, "ms": 1e6}[b["time_unit"]]
            for b in json.loads(done.stdout)["benchmarks"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="the build tree (its tests/test_control and bin/ankle-bench)")
    ap.add_argument("--test-control", help="the test_control binary, instead of the build tree's")
    ap.add_argument("--bench", help="the ankle-bench binary, instead of the build tree's")
    ap.add_argument("--min-time", default="0.5", help="ankle-bench's --benchmark_min_time (s)")
    ap.add_argument("--smoke", action="store_true", help="report the cost per cycle, do not judge it")
    args = ap.parse_args()
    figures, failed = run_tests(args.test_control or os.path.join(args.build, "tests", "test_control"))
    costs = run_cost(args.bench or os.path.join(args.build, "bin", "ankle-bench"), args.min_time)
    missed = list(failed)
    print("| figure | measured | target | met |")
    print("|---|---|---|---|")
    for key, what, unit, target in FIGURES:
        if key not in figures:
            missed.append(f"{key}: not measured")
            print(f"| {what} | not measured | ≤ {target:g} {unit} | no |")
            continue
        ok = figures[key] <= target
        if not ok:
            missed.append(f"{key}: {figures[key]:g} {unit} > {target:g}")
        print(f"| {what} | {figures[key]:.3g} {unit} | ≤ {target:g} {unit} | {'yes' if ok else 'no'} |")
    share = (figures.get("assist_share_measured"), figures.get("assist_share_simulated"))
    if None not in share:
        print(f"| (the share itself: measured / simulated) | {share[0]:.3f} / {share[1]:.3f} | | |")
    if not costs:
        missed.append("ankle-bench ran no active/ benchmark")
    for name, ns in sorted(costs.items()):
        ok = ns <= COST_TARGET_NS or args.smoke
        if not ok:
            missed.append(f"{name}: {ns:g} ns")
        print(f"| the admittance's cost per cycle, `{name}` (CPU) | {ns:.3g} ns | ≤ 20 µs | {'yes' if ns <= COST_TARGET_NS else 'no'} |")
    for m in missed:
        print(f"MISSED {m}")
    print(f"{len(FIGURES) + len(costs) - len(missed)} passed, {len(missed)} failed")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
