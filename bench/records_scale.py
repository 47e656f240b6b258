#!/usr/bin/env python3
"""The records service at a clinic's scale (bench/README.md, "records"): ankle-records with a
PostgreSQL cluster of its own (tests/clinic/pg.py, made durable here: fsync on, as a records
host runs it) and robots from bench/records_load.cpp (at most 5 processes, the real DDS
publisher and IDL mapping, one participant per robot), for a bounded time. Measured:
- lag: from each RepetitionReport's and SessionSummary's source timestamp (ended_unix_s, set
  when the robot hands it over) to its row's commit (track_commit_timestamp), p50/p99/max;
- missing: what the robots sent that is not in PostgreSQL (sessions, repetitions, summaries, each
  robot by its store instance); duplicated: rows beyond one per key, and conflicts;
- the service's CPU (utime + stime over the run) and RSS (largest sampled, and VmHWM);
- the database's size per 1 000 sessions (its growth over the run, per completed session).
Run it in a private loopback-only network namespace:
  scripts/netns.sh python3 bench/records_scale.py --robots 50 --seconds 180
  scripts/netns.sh python3 bench/records_scale.py --robots 5 --seconds 20 --check   (the smoke)
Prints one JSON object; --check fails (exit 1) on anything missing or duplicated."""
import argparse
import json
import os
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "clinic"))
import pg  # noqa: E402

BIN = os.environ.get("ANKLE_BIN_DIR", os.path.join(HERE, "..", "build", "bin"))


def proc_cpu_s(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def proc_kb(pid, key):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return 0


def durable(cluster):
    """The records host's settings, not a test's: every commit on the disk."""
    with open(os.path.join(cluster.data, "postgresql.conf"), "a") as f:
        f.write("fsync = on\nfull_page_writes = on\ntrack_commit_timestamp = on\n")
    pg._as_postgres(os.path.join(pg._BIN, "pg_ctl"), "-D", cluster.data, "-m", "fast", "-w",
                    "stop")
    cluster.start()


def lag_ms(db, table):
    (row,) = db.psql_rows(
        "SELECT count(*), percentile_cont(ARRAY[0.5, 0.99]) WITHIN GROUP (ORDER BY l), max(l) "
        "FROM (SELECT 1000 * extract(epoch FROM pg_xact_commit_timestamp(xmin) - ended_at) AS l "
        f"FROM {table}) AS x")
    p50, p99 = (float(v) for v in row[1].strip("{}").split(",")) if row[1] else (None, None)
    return {"rows": int(row[0]), "p50_ms": p50, "p99_ms": p99,
            "max_ms": float(row[2]) if row[2] else None}


def percentile(sorted_values, q):
    """As PostgreSQL's percentile_cont: linear between the two nearest ranks."""
    if not sorted_values:
        return None
    x = q * (len(sorted_values) - 1)
    lo = int(x)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (x - lo)


def lag_summary(values):
    v = sorted(values)
    return {"rows": len(v), "p50_ms": percentile(v, 0.5), "p99_ms": percentile(v, 0.99),
            "max_ms": v[-1] if v else None}


def lag_by_sends(db, robots):
    """The reports' lag split: those their robot sent once, and those it resent (the row may
    come from any of the sends; its lag counts from the source timestamp all the same)."""
    resent = {(r["store_instance"], int(s), int(i)) for r in robots
              for s, i in r["resent"]["repetitions"]}
    once, again = [], []
    for instance, session, idx, lag in db.psql_rows(
            "SELECT d.store_instance, t.session_id, t.idx, "
            "1000 * extract(epoch FROM pg_xact_commit_timestamp(t.xmin) - t.ended_at) "
            "FROM repetition_reports t JOIN devices d ON d.id = t.device"):
        (again if (instance, int(session), int(idx)) in resent else once).append(float(lag))
    return {"sent_once": lag_summary(once), "resent": lag_summary(again)}


def resends_per_robot(robots):
    counts = sorted(r["resent"]["resends"] for r in robots)
    by_topic = {}
    for r in robots:
        for topic, n in r["resent"]["by_topic"].items():
            by_topic[topic] = by_topic.get(topic, 0) + n
    return {"total": sum(counts), "robots_resending": sum(1 for c in counts if c),
            "min": counts[0] if counts else 0, "median": percentile(counts, 0.5),
            "max": counts[-1] if counts else 0, "by_topic": by_topic}


class Db:
    def __init__(self, cluster, name):
        self.cluster, self.name = cluster, name

    def psql_rows(self, sql):
        return self.cluster.psql(self.name, sql)

    def value(self, sql):
        return self.psql_rows(sql)[0][0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=50)
    ap.add_argument("--processes", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--per-minute", type=float, default=10.0, help="repetitions per robot")
    ap.add_argument("--repetitions", type=int, default=10, help="per session")
    ap.add_argument("--domain", type=int, default=77)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    processes = max(1, min(args.processes, 5, args.robots))

    cluster = pg.Cluster()
    records = loaders = None
    try:
        durable(cluster)
        db = Db(cluster, cluster.new_database())
        records = subprocess.Popen(
            [os.path.join(BIN, "ankle-records"), "--database", cluster.conninfo(db.name),
             "--dds-domain", str(args.domain)], stderr=subprocess.PIPE, text=True)
        for _ in range(50):
            line = records.stderr.readline()
            if "listening on domain" in line or not line:
                break
        assert "listening on domain" in line, line
        tail = []
        threading.Thread(target=lambda: tail.extend(records.stderr), daemon=True).start()
        empty_bytes = int(db.value("SELECT pg_database_size(current_database())"))

        load_before = open("/proc/loadavg").read().split()[:3]
        per = [args.robots // processes + (1 if i < args.robots % processes else 0)
               for i in range(processes)]
        cpu_before, started = proc_cpu_s(records.pid), time.time()
        loaders = [subprocess.Popen(
            [os.path.join(BIN, "ankle-records-load"), "--robots", str(n),
             "--first", str(1 + sum(per[:i])), "--dds-domain", str(args.domain),
             "--seconds", str(args.seconds), "--per-minute", str(args.per_minute),
             "--repetitions", str(args.repetitions)], stdout=subprocess.PIPE, text=True)
            for i, n in enumerate(per)]
        rss_max_kb = 0
        while any(p.poll() is None for p in loaders):
            rss_max_kb = max(rss_max_kb, proc_kb(records.pid, "VmRSS"))
            time.sleep(1.0)
        elapsed = time.time() - started
        cpu_s = proc_cpu_s(records.pid) - cpu_before
        load_after = open("/proc/loadavg").read().split()[:3]
        robots = []
        unacknowledged = 0
        for p in loaders:
            out = json.loads(p.stdout.read())
            robots += out["robots"]
            unacknowledged += out["unacknowledged"]
        hwm_kb = proc_kb(records.pid, "VmHWM")

        sent = {k: sum(r[k] for r in robots)
                for k in ("sessions_started", "sessions_completed", "repetitions")}
        per_device = {(r[0], r[1]): r[2:] for r in db.psql_rows(
            "SELECT d.store_instance, d.device_id, "
            "(SELECT count(*) FROM sessions s WHERE s.device = d.id), "
            "(SELECT count(*) FROM session_summaries s WHERE s.device = d.id), "
            "(SELECT count(*) FROM repetition_reports s WHERE s.device = d.id) FROM devices d")}
        missing = {"sessions": 0, "summaries": 0, "repetitions": 0}
        for r in robots:
            got = [int(v) for v in per_device.get((r["store_instance"], r["device_id"]),
                                                   [0, 0, 0])]
            missing["sessions"] += max(0, r["sessions_started"] - got[0])
            missing["summaries"] += max(0, r["sessions_completed"] - got[1])
            missing["repetitions"] += max(0, r["repetitions"] - got[2])
        # Rows beyond what was sent (the keys forbid two of one key: this counts any other).
        rows = {k: sum(int(v[i]) for v in per_device.values())
                for i, k in enumerate(("sessions", "summaries", "repetitions"))}
        duplicated = {"sessions": rows["sessions"] - sent["sessions_started"] + missing["sessions"],
                      "summaries": rows["summaries"] - sent["sessions_completed"] +
                      missing["summaries"],
                      "repetitions": rows["repetitions"] - sent["repetitions"] +
                      missing["repetitions"],
                      "conflicts": int(db.value("SELECT count(*) FROM conflicts"))}
        size = int(db.value("SELECT pg_database_size(current_database())"))
        result = {
            "robots": args.robots, "processes": processes, "seconds": round(elapsed, 1),
            "loadavg_before": load_before, "loadavg_after": load_after,
            "sent": sent, "rows": rows, "missing": missing, "duplicated": duplicated,
            "unacknowledged_at_end": unacknowledged,
            "unacknowledged_records": {r["device_id"]: r["unacknowledged"] for r in robots
                                       if r["unacknowledged"]},
            "outbox_resent": sum(r["outbox_resent"] for r in robots),
            "lag_repetition_reports": lag_ms(db, "repetition_reports"),
            "lag_session_summaries": lag_ms(db, "session_summaries"),
            "lag_repetition_reports_by_sends": lag_by_sends(db, robots),
            "resends_per_robot": resends_per_robot(robots),
            "service_cpu_percent_of_one_core": round(100 * cpu_s / elapsed, 1),
            "service_rss_max_mb": round(rss_max_kb / 1024, 1),
            "service_vmhwm_mb": round(hwm_kb / 1024, 1),
            "database_growth_mb": round((size - empty_bytes) / 2**20, 2),
            "mb_per_1000_sessions": round((size - empty_bytes) / 2**20 * 1000 /
                                          max(1, sent["sessions_completed"]), 1),
        }
        records.terminate()
        records.wait(timeout=30)
        time.sleep(0.5)
        stop = [line for line in tail if "stopped:" in line]
        result["service_stop_line"] = stop[-1].strip() if stop else "".join(tail[-5:])
        transactions = [line for line in tail if "transactions:" in line]
        result["service_transactions"] = (transactions[-1].split("transactions:", 1)[1].strip()
                                          if transactions else None)
        result["service_log"] = [line.strip() for line in tail
                                 if "stopped:" not in line and "transactions:" not in line][-20:]
        print(json.dumps(result, indent=1))
        if args.check:
            bad = sum(missing.values()) + sum(duplicated.values()) + unacknowledged
            if bad or result["lag_repetition_reports"]["rows"] != sent["repetitions"]:
                print("records_scale: FAIL: missing, duplicated or unacknowledged records",
                      file=sys.stderr)
                return 1
        return 0
    finally:
        for p in loaders or []:
            if p.poll() is None:
                p.kill()
        if records and records.poll() is None:
            records.kill()
        cluster.stop()


if __name__ == "__main__":
    sys.exit(main())
