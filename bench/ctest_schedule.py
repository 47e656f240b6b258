#!/usr/bin/env python3
"""Replays a test run's timings under ctest's scheduling, to see what the suite's wall time
would be with other slots (PROCESSORS), COSTs or locks (bench/README.md, "The test suite's own
time"). It does what CMake 3.25's ctest does on a new machine (no CTestCostData.txt yet): the
tests in COST order, highest first, ties in definition order; at the start and at each test's
end it walks that list, starting every test whose slots are free, whose RESOURCE_LOCKs no
running test holds and whose dependencies (DEPENDS, fixtures) have ended, and passing over
one that does not fit for the next that does; a RUN_SERIAL test starts only when nothing runs,
and nothing starts beside it.

The tests and their properties come from a build tree (`ctest --show-only=json-v1`, which
rewrites that tree's Testing/Temporary/LastTest.log: keep a copy of a run's), their
seconds from a run (its Testing/Temporary/CTestCostData.txt: name, runs, seconds). A test of
the run that this tree does not have (a GoogleTest binary not built here) is replayed as
GoogleTest cases are defined, one slot and no COST.

    bench/ctest_schedule.py --build build --costs /tmp/fresh/build/Testing/Temporary/CTestCostData.txt \
        --exclude lint.clang_tidy --timeline 30

It predicts, it does not measure: each test keeps the seconds it took in that run, whatever
runs beside it now."""
import argparse
import json
import subprocess
import sys


def tests_of(listing):
    """The tests of a `ctest --show-only=json-v1` listing, in definition order, with what the
    scheduler reads."""
    tests = []
    for t in json.loads(listing)["tests"]:
        if t["name"].endswith("_NOT_BUILT"):
            continue
        props = {p["name"]: p["value"] for p in t.get("properties", [])}
        tests.append({"name": t["name"], "slots": int(props.get("PROCESSORS", 1)),
                      "cost": float(props.get("COST", 0)), "locks": set(props.get("RESOURCE_LOCK", [])),
                      "serial": bool(props.get("RUN_SERIAL", False)),
                      "depends": set(props.get("DEPENDS", []))})
    return tests


def seconds_of(cost_file):
    seconds = {}
    with open(cost_file) as f:
        for line in f:
            fields = line.split()
            if len(fields) == 3:  # the file ends with a list of failed tests, one field a line
                seconds[fields[0]] = float(fields[2])
    return seconds


def replay(tests, seconds, parallel):
    """(wall seconds, {name: start second}) of the run ctest would make."""
    pending = sorted(tests, key=lambda t: -t["cost"])  # stable: definition order for ties
    names = {t["name"] for t in tests}
    running, ended, held = [], set(), set()
    used, serial_running, now, starts = 0, False, 0.0, {}

    def start_what_fits():
        nonlocal used, serial_running
        free = parallel - used
        if free <= 0 or serial_running:
            return
        for t in list(pending):
            if serial_running:
                break
            if t["serial"] and used > 0:
                continue
            slots = min(t["slots"], parallel)
            ready = all(d in ended or d not in names for d in t["depends"])
            if slots <= free and not (t["locks"] & held) and ready:
                pending.remove(t)
                held.update(t["locks"])
                used += slots
                free -= slots
                serial_running = t["serial"]
                starts[t["name"]] = now
                running.append((now + seconds.get(t["name"], 0.0), slots, t))
            elif free == 0:
                break

    start_what_fits()
    while running:
        running.sort(key=lambda r: r[0])
        now, slots, t = running.pop(0)
        ended.add(t["name"])
        held.difference_update(t["locks"])
        used -= slots
        serial_running = serial_running and not t["serial"]
        start_what_fits()
    if pending:
        sys.exit(f"ctest_schedule: never started: {[t['name'] for t in pending][:5]}")
    return now, starts


def main():
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = a.add_mutually_exclusive_group(required=True)
    source.add_argument("--build", help="the build tree whose tests are replayed")
    source.add_argument("--tests-json", help="instead, a saved `ctest --show-only=json-v1` of one")
    a.add_argument("--costs", required=True, help="a run's CTestCostData.txt (the seconds)")
    a.add_argument("--parallel", type=int, default=4, help="ctest --parallel (scripts/test.sh: twice the cores)")
    a.add_argument("--exclude", action="append", default=[], help="a test left out (e.g. lint.clang_tidy)")
    a.add_argument("--timeline", type=float, metavar="SECONDS",
                   help="list when each test of at least SECONDS starts and ends")
    o = a.parse_args()
    seconds = seconds_of(o.costs)
    if o.build:
        listing = subprocess.run(["ctest", "--show-only=json-v1"], cwd=o.build, check=True,
                                 capture_output=True, text=True).stdout
    else:
        with open(o.tests_json) as f:
            listing = f.read()
    tests = [t for t in tests_of(listing) if t["name"] not in o.exclude]
    known = {t["name"] for t in tests}
    unbuilt = [n for n in seconds if n not in known and n not in o.exclude]
    tests += [{"name": n, "slots": 1, "cost": 0.0, "locks": set(), "serial": False, "depends": set()}
              for n in unbuilt]
    wall, starts = replay(tests, seconds, o.parallel)
    slot_seconds = sum(min(t["slots"], o.parallel) * seconds.get(t["name"], 0.0) for t in tests)
    print(f"{len(tests)} tests ({len(unbuilt)} of the run not in this tree, replayed with one slot); "
          f"slots x seconds / {o.parallel} = {slot_seconds / o.parallel:.0f} s; replayed wall time {wall:.0f} s")
    if o.timeline is not None:
        for name, start in sorted(starts.items(), key=lambda s: s[1]):
            if seconds.get(name, 0.0) >= o.timeline:
                print(f"  {start:6.0f} {start + seconds[name]:6.0f}  {name}")


if __name__ == "__main__":
    main()
