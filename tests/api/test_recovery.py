"""kill -9 during a session: the restart finds it interrupted with every finished repetition,
the database intact, and the drives disabled until a reset."""
import os
import signal
import sqlite3
import time

from conftest import SHORT_PLAN, new_patient


def test_kill_9_mid_session_leaves_a_consistent_record_and_a_safe_device(fresh_server):
    c = fresh_server.login("therapist")
    c.make_ready()
    p = new_patient(c)
    sid = c.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=10)}).json()["id"]
    assert c.post(f"/sessions/{sid}/start").status_code == 200
    deadline = time.time() + 30
    while time.time() < deadline and len(c.get(f"/sessions/{sid}").json()["repetitions"]) < 2:
        c.keepalive()
        time.sleep(0.1)
    session = c.get(f"/sessions/{sid}").json()
    done = len(session["repetitions"])
    assert done >= 2, (session["state"], session["events"], c.device()["faults"])
    fresh_server.proc.send_signal(signal.SIGKILL)
    fresh_server.proc.wait(timeout=10)
    fresh_server.proc.stdout.close()
    fresh_server.proc = None

    db = os.path.join(fresh_server.data_dir, "ankled.db")
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()

    fresh_server.start()
    c = fresh_server.login("therapist")
    s = c.get(f"/sessions/{sid}").json()
    assert s["state"] == "interrupted"
    assert len(s["repetitions"]) >= done
    assert [r["index"] for r in s["repetitions"]] == list(range(len(s["repetitions"])))
    d = c.device()
    assert d["state"] == "idle" and "restart" in d["faults"]
    assert all(x["state"] != "operation_enabled" for x in d["drives"])
    time.sleep(0.5)
    assert all(x["state"] != "operation_enabled" for x in c.device()["drives"])
    assert c.post(f"/sessions/{sid}/start").status_code == 409
    assert c.post("/device/home").status_code == 409  # latched until a person resets
    assert c.post("/device/reset").status_code == 200
    c.make_ready()
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()
