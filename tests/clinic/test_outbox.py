"""Nothing lost beyond the DDS history (docs/clinic.md, "The outbox"): each robot keeps its
records in its SQLite outbox until the records service acknowledges them.
- The service away while three robots run 20 sessions each (the robots' DDS histories keep
  8 sessions), then started: every session, report and safety event in PostgreSQL exactly once;
  the service killed with SIGKILL mid-backfill and started again, and one robot restarted
  mid-backfill, change nothing of that (one run of sessions for both: the suite's time).
- PostgreSQL killed with SIGKILL while records are written, and started again: the same.
- A robot stopped dead right after its store committed a session's end (the fault-injection
  point ANKLED_FAULT_EXIT_AFTER_WRITE), and started again: the clinic has the session's
  summary, once (the record and its outbox row are one SQLite transaction)."""
import os
import signal
import sqlite3
import threading
import time

import requests

from conftest import Records, wait_until
from robots import Robot, next_domain

SESSIONS = 20
ESTOP_AT = 7  # the session of each robot stopped by an e-stop (a safety event, an abort)
# A robot's resend page: each robot's backfill (20 sessions, 3 to 4 records a session) takes
# two passes 250 ms apart, so that the service is killed, and a robot restarted, mid-backfill
# (the service commits and acknowledges what it has in one batch: a single page is gone at once).
PAGE = 50


def robot_truth(robot):
    """What the robot's own record holds: its sessions, repetitions and safety events."""
    db = sqlite3.connect(os.path.join(robot.server.data_dir, "ankled.db"), timeout=10)
    try:
        return {
            "sessions": sorted(r[0] for r in db.execute(
                "SELECT id FROM sessions WHERE state IN ('completed','stopped','aborted')")),
            "repetitions": sorted(tuple(r) for r in db.execute(
                "SELECT session_id, idx FROM repetitions")),
            "events": db.execute("SELECT count(*) FROM safety_events").fetchone()[0],
        }
    finally:
        db.close()


def records_of(db, robot):
    """The same of the robot in PostgreSQL, every row (a duplicate would show twice)."""
    device = f"(SELECT id FROM devices WHERE device_id = '{robot.device_id}')"
    return {
        "sessions": sorted(int(r[0]) for r in db.rows(
            f"SELECT session_id FROM session_summaries WHERE device = {device}")),
        "repetitions": sorted((int(r[0]), int(r[1])) for r in db.rows(
            f"SELECT session_id, idx FROM repetition_reports WHERE device = {device}")),
        "events": db.count("safety_events", f"device = {device}"),
    }


def check_exactly_once(db, robots):
    for r in robots:
        truth, recorded = robot_truth(r), records_of(db, r)
        assert recorded == truth, (r.device_id, recorded, truth)
        assert db.count("sessions", f"device = (SELECT id FROM devices WHERE device_id = "
                                    f"'{r.device_id}')") == len(truth["sessions"])
    # Each safety event by its robot's outbox sequence, none without one.
    assert db.count("safety_events", "seq IS NULL") == 0
    assert db.count("conflicts") == 0


def run_sessions(robot, count, errors):
    """`count` one-cycle sessions one after another, the ESTOP_AT-th ended by an e-stop."""
    try:
        for i in range(1, count + 1):
            if i == ESTOP_AT:
                sid = robot.start_session(3)
                robot.therapist.wait_session(sid, ("running",))
                assert robot.therapist.post("/device/estop").status_code == 200
                robot.therapist.wait_session(sid, ("aborted",))
            else:
                robot.run_session(1)
    except BaseException as e:  # noqa: B902 - handed to the test's thread
        errors.append(e)


def run_on_all(robots, count):
    errors = []
    threads = [threading.Thread(target=run_sessions, args=(r, count, errors)) for r in robots]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors


def mid_backfill(db, robot, full, timeout=60):
    """Returns once the robot's backfill has begun (some of it acknowledged, or some of it in
    PostgreSQL) and is not over. It sends a page of PAGE every 250 ms, so the outbox is read
    without a pause in between."""
    device = f"(SELECT id FROM devices WHERE device_id = '{robot.device_id}')"
    deadline = time.time() + timeout
    seen = []
    while time.time() < deadline:
        seen.append(robot.outbox_size())
        if 0 < seen[-1] < full:
            return
        assert seen[-1] > 0, f"the backfill was over before it was seen: {seen[-5:]}"
        if len(seen) % 5 == 0 and db.count("sessions", f"device = {device}") > 0 and \
                robot.outbox_size() > 0:
            return
        time.sleep(0.005)
    raise AssertionError(f"never a backfill: {seen[-5:]}")


def settled_outboxes(robots, quiet_s=1.0, timeout=15):
    """The robots' outbox sizes once they stop changing: a service killed with SIGKILL may have
    sent acknowledgements that the robots apply after its death (207 acknowledged by the next
    service against 256 counted at once after the kill, on a loaded CI machine)."""
    sizes, since = [r.outbox_size() for r in robots], time.time()
    deadline = time.time() + timeout
    while time.time() - since < quiet_s and time.time() < deadline:
        time.sleep(0.1)
        now = [r.outbox_size() for r in robots]
        if now != sizes:
            sizes, since = now, time.time()
    return sizes


def outboxes_empty(robots):
    return all(r.outbox_size() == 0 for r in robots)


def test_a_service_away_for_60_sessions_killed_mid_backfill_records_each_once_a_robot_restarted(
        tmp_path, db):
    domain = next_domain()
    robots = [Robot(tmp_path, f"ward-{n}-{domain}", domain) for n in "efg"]
    records = None
    try:
        # A service that met the robots, then went away: every record since waits on the robots.
        records = Records(db, domain)
        wait_until(lambda: db.count("devices") == 3, "the robots met")
        records.stop()
        run_on_all(robots, SESSIONS)
        pending = [r.outbox_size() for r in robots]
        # Far more than the DDS histories keep (8 sessions' reports and summaries).
        assert all(p >= SESSIONS * 3 for p in pending), pending
        assert db.count("session_summaries") == 0

        records = Records(db, domain)
        # Killed once the backfill has begun, before it is done: what it wrote and did not
        # acknowledge yet comes again, and is found there.
        mid_backfill(db, robots[0], pending[0])
        records.stop(signal.SIGKILL)
        waiting = settled_outboxes(robots)
        assert any(waiting), waiting
        records = Records(db, domain)
        # A robot restarted once the new service's backfill has begun, and before it is done.
        restarted = max(robots, key=lambda r: r.outbox_size())
        mid_backfill(db, restarted, restarted.outbox_size())
        restarted.restart()
        wait_until(lambda: outboxes_empty(robots), "every outbox acknowledged", timeout=90)
        check_exactly_once(db, robots)
        for r in robots:
            assert records_of(db, r)["sessions"] == list(range(1, SESSIONS + 1))
            estops = db.rows("SELECT e.session_id FROM safety_events e JOIN devices d ON "
                             f"d.id = e.device WHERE d.device_id = '{r.device_id}' AND "
                             "e.kind = 'estop'")
            assert estops == [[str(ESTOP_AT)]], estops
        stats = records.stop()
        assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
        assert stats["acknowledged"] >= sum(waiting)
    finally:
        if records:
            records.stop()
        for r in robots:
            r.stop()


def postgres_processes(cluster):
    """The cluster's postmaster and its children (the backends, the writer, ...)."""
    with open(os.path.join(cluster.data, "postmaster.pid")) as f:
        postmaster = int(f.readline())
    pids = [postmaster]
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == postmaster:
                        pids.append(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return pids


def test_postgres_killed_mid_write_loses_and_doubles_nothing(tmp_path, db, cluster):
    domain = next_domain()
    robots = [Robot(tmp_path, f"ward-{n}-{domain}", domain) for n in "hi"]
    records = Records(db, domain)
    try:
        wait_until(lambda: db.count("devices") == 2, "the robots met")
        worker = threading.Thread(target=run_on_all, args=(robots, 8))
        worker.start()
        # Killed while the robots' reports are being written, and away for a few seconds.
        wait_until(lambda: db.count("repetition_reports") >= 4, "the first reports written")
        for pid in postgres_processes(cluster):
            os.kill(pid, signal.SIGKILL)
        time.sleep(4)
        cluster.start()
        worker.join()
        wait_until(lambda: outboxes_empty(robots), "every outbox acknowledged", timeout=90)
        check_exactly_once(db, robots)
        for r in robots:
            assert records_of(db, r)["sessions"] == list(range(1, 9))
        stats = records.stop()
        assert stats["reconnects"] >= 1 and stats["rejected"] == 0, records.stderr()
    finally:
        records.stop()
        for r in robots:
            r.stop()


FAULT_EXIT = 75  # server/service/src/store_sink.hpp's kFaultExitCode


def test_a_robot_dead_right_after_committing_a_session_end_sends_it_once_restarted(
        tmp_path, db, monkeypatch):
    domain = next_domain()
    records = Records(db, domain)
    monkeypatch.setenv("ANKLED_FAULT_EXIT_AFTER_WRITE", "session end")
    robot = Robot(tmp_path, f"ward-l-{domain}", domain)
    monkeypatch.delenv("ANKLED_FAULT_EXIT_AFTER_WRITE")  # the restart below runs as usual
    try:
        wait_until(lambda: db.count("devices") == 1, "the robot met")
        robot.start_session(1)
        # Dead the instant its store committed the session's end, before anything else of it
        # (kept alive until then: the dead-man pauses a session nobody watches).
        deadline = time.time() + 60
        while robot.server.proc.poll() is None and time.time() < deadline:
            try:
                robot.therapist.keepalive()
            except requests.ConnectionError:
                pass
            time.sleep(0.05)
        assert robot.server.proc.wait(timeout=5) == FAULT_EXIT, robot.server.proc.returncode
        assert robot_truth(robot)["sessions"] == [1]
        robot.restart()
        wait_until(lambda: db.count("session_summaries") == 1 and robot.outbox_size() == 0,
                   "the session's summary recorded and acknowledged", timeout=30)
        check_exactly_once(db, [robot])
        stats = records.stop()
        assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
    finally:
        records.stop()
        robot.stop()
