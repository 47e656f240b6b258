"""Adversarial test of a real `ankled` (docs/security.md): fifty kill -9 at random moments of a
session's life. A file (and a ctest test, adversarial.kills) of its own: it spends most of its
minute waiting on restarts, beside the rest of the adversarial suite."""
import os
import random
import signal
import sqlite3
import time

from conftest import SHORT_PLAN, Client, new_patient


def test_fifty_kill_9_at_random_moments_leave_a_sound_database(fresh_server):
    """kill -9 of ankled at random moments of a session's life: every restart finds an intact
    database, the killed session marked interrupted (or finished), nothing half-written."""
    s = fresh_server
    rng = random.Random(50)
    deadline = time.time() + 300
    # One login: its token is in the database, so it outlives every kill.
    token = s.login("therapist").token
    for k in range(50):
        assert time.time() < deadline, f"kill {k}: out of time"
        c = Client(s, token)  # a new connection to the new process
        c.make_ready()
        p = new_patient(c)
        sid = c.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=3)}).json()["id"]
        started = c.post(f"/sessions/{sid}/start").status_code == 200
        time.sleep(rng.uniform(0.0, 1.5))
        s.proc.send_signal(signal.SIGKILL)
        s.proc.wait(timeout=10)
        s.proc.stdout.close()
        s.proc = None
        db = sqlite3.connect(os.path.join(s.data_dir, "ankled.db"))
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        db.close()
        s.start()
        c = Client(s, token)
        state = c.get(f"/sessions/{sid}").json()["state"]
        assert state in (("interrupted", "completed", "aborted") if started else ("created",)), (k, state)
        d = c.device()
        assert d["state"] == "idle" and "restart" in d["faults"], d
