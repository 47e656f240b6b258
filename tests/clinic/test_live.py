"""A robot that never comes back (docs/clinic.md, "Each robot's live state"): from Heartbeat and
DeviceState each robot has a live state in PostgreSQL (`device_live`). A robot killed with SIGKILL
mid-session is, once the service's timeout has passed, offline since its last heartbeat, and its
last known state is kept exactly as it was: the session it was running still says `running`, its
last DeviceState is the one it sent, nothing made up. The other robot stays online."""
import signal
import time

from conftest import Records, stop_all, wait_until
from robots import Robot, next_domain

OFFLINE_AFTER_S = 3
LIVE = ("online", "extract(epoch FROM offline_since)", "extract(epoch FROM last_heartbeat_at)",
        "last_heartbeat_state", "state_stamp", "state", "latched", "faults", "session_id",
        "patient_pseudonym", "session_state", "session_state_at", "cycle", "cycles")


def live(db, device_id):
    """The robot's row of device_live; {} until its identity has been recorded."""
    rows = db.rows(f"SELECT {', '.join(LIVE)} FROM device_live WHERE device_id = '{device_id}'")
    assert len(rows) <= 1, rows
    return dict(zip(LIVE, rows[0])) if rows else {}


def last_known(row):
    """What the robot last said: everything but its liveness."""
    return {k: v for k, v in row.items() if k not in
            ("online", "extract(epoch FROM offline_since)",
             "extract(epoch FROM last_heartbeat_at)")}


def test_a_robot_killed_is_offline_since_its_last_heartbeat_and_keeps_its_last_state(db,
                                                                                      tmp_path):
    domain = next_domain()
    records = Records(db, domain, "--offline-after-s", str(OFFLINE_AFTER_S))
    robots = []
    try:
        staying = Robot(tmp_path, f"ward-f-{domain}", domain)
        robots.append(staying)
        dying = Robot(tmp_path, f"ward-g-{domain}", domain)
        robots.append(dying)
        for robot in robots:
            wait_until(lambda: live(db, robot.device_id).get("online") == "t",
                       f"{robot.device_id} online", timeout=30)
        sid = dying.start_session(cycles=500)
        dying.therapist.wait_session(sid, ("running",), timeout=30)
        wait_until(lambda: live(db, dying.device_id).get("session_state") == "running",
                   "the running session in PostgreSQL", timeout=30)

        dying.server.proc.send_signal(signal.SIGKILL)
        dying.server.proc.wait(timeout=10)
        killed_at = time.time()
        time.sleep(1.0)  # what was in flight when it died is written
        before = last_known(live(db, dying.device_id))
        assert before["session_state"] == "running" and before["session_id"] == str(sid), before
        assert before["state"] and before["last_heartbeat_state"], before

        wait_until(lambda: live(db, dying.device_id)["online"] == "f", "the killed robot offline",
                   timeout=OFFLINE_AFTER_S + 15)
        found_at = time.time()
        after = live(db, dying.device_id)
        offline_since = float(after["extract(epoch FROM offline_since)"])
        # Its last heartbeat (twice a second) came shortly before the kill, and not after it.
        assert killed_at - 2.0 < offline_since <= killed_at, (offline_since, killed_at)
        assert after["extract(epoch FROM last_heartbeat_at)"] == \
            after["extract(epoch FROM offline_since)"]
        # Offline only once the timeout had passed since that heartbeat.
        assert found_at >= offline_since + OFFLINE_AFTER_S, (found_at, offline_since)
        # Its last known state exactly as it was: nothing invented for a robot that is away.
        assert last_known(after) == before
        n_states = db.count("device_states", "device = (SELECT id FROM devices WHERE "
                            f"device_id = '{dying.device_id}')")

        # Twice the timeout later: still offline since the same heartbeat, still nothing new;
        # the robot that stayed is online all along.
        time.sleep(2 * OFFLINE_AFTER_S)
        later = live(db, dying.device_id)
        assert later == after
        assert db.count("device_states", "device = (SELECT id FROM devices WHERE "
                        f"device_id = '{dying.device_id}')") == n_states
        stayed = live(db, staying.device_id)
        assert stayed["online"] == "t" and stayed["extract(epoch FROM offline_since)"] == "", \
            stayed
        assert time.time() - float(stayed["extract(epoch FROM last_heartbeat_at)"]) < \
            OFFLINE_AFTER_S + 5.5
    finally:
        stats = stop_all(records, robots)
    assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
    rows = {r: db.value(f"SELECT id FROM devices WHERE device_id = '{r.device_id}'")
            for r in robots}
    said = records.stderr()
    assert f"device row {rows[dying]} offline" in said, said
    assert f"device row {rows[staying]} offline" not in said, said


def test_a_robot_that_dies_while_no_service_runs_is_offline_since_its_last_heartbeat(db,
                                                                                       tmp_path):
    """The service stopped (SIGTERM) writes each online robot's last heartbeat as it arrived;
    the robot then dies while no service runs. The next service, which never hears it, finds it
    offline since that heartbeat once its own timeout has passed."""
    domain = next_domain()
    records = Records(db, domain, "--offline-after-s", str(OFFLINE_AFTER_S))
    robot = Robot(tmp_path, f"ward-h-{domain}", domain)
    second = None
    try:
        wait_until(lambda: live(db, robot.device_id).get("online") == "t", "the robot online",
                   timeout=30)
        # Heartbeats are written at most every 5 s: stopped 3.5 s after the last write (at 5 s),
        # seven heartbeats have arrived since.
        time.sleep(8.5)
        signalled_at = time.time()
        records.stop()
        stopped_at = time.time()
        before = last_known(live(db, robot.device_id))
        robot.server.proc.send_signal(signal.SIGKILL)
        robot.server.proc.wait(timeout=10)

        second = Records(db, domain, "--offline-after-s", str(OFFLINE_AFTER_S))
        started_at = time.time()
        assert live(db, robot.device_id).get("online") == "t"  # as far as anyone knows yet
        wait_until(lambda: live(db, robot.device_id)["online"] == "f", "the dead robot offline",
                   timeout=OFFLINE_AFTER_S + 15)
        assert time.time() >= started_at + OFFLINE_AFTER_S - 0.5
        after = live(db, robot.device_id)
        offline_since = float(after["extract(epoch FROM offline_since)"])
        # The heartbeat the first service received last (twice a second), not an older write.
        assert signalled_at - 1.0 < offline_since <= stopped_at, \
            (offline_since, signalled_at, stopped_at)
        assert last_known(after) == before
    finally:
        records.stop()
        if second:
            second.stop()
        if robot.server.proc:
            robot.stop()
