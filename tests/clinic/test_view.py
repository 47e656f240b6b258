"""The clinic view's JSON (docs/clinic.md, "The clinic view"): ankle-records serves, on its own
port, every robot and its live state, the day's sessions across robots and each patient's
progress over all robots, behind the tablet's login rules with accounts of the records host's
own (`ankle-records user add`). Two robots treat the same pseudonym; one is then killed."""
import signal
import subprocess
import time

import requests

from conftest import RECORDS, Records, stop_all, wait_until
from robots import Robot, next_domain

PASSWORD = "clinic-pass-1"


def add_user(accounts, name, role):
    r = subprocess.run([RECORDS, "--accounts", str(accounts), "user", "add", name, "--role", role,
                        "--password-stdin"], input=PASSWORD + "\n",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert f"user '{name}' ({role}) added" in r.stdout


def test_the_clinic_view_shows_every_robot_the_days_sessions_and_progress(db, tmp_path):
    accounts = tmp_path / "clinic-accounts.db"
    add_user(accounts, "head", "admin")
    domain = next_domain()
    records = Records(db, domain, "--offline-after-s", "3", "--listen", "127.0.0.1:0",
                      "--accounts", str(accounts))
    assert records.view_port, records.stderr()
    base = f"http://127.0.0.1:{records.view_port}/records/v1"
    robots = []
    try:
        # Without a token nothing but the login; a wrong password is refused.
        assert requests.get(base + "/clinic/robots", timeout=10).status_code == 401
        r = requests.post(base + "/auth/login", json={"username": "head", "password": "nope"},
                          timeout=30)
        assert r.status_code == 401 and r.json()["error"]["code"] == "bad_credentials"
        r = requests.post(base + "/auth/login", json={"username": "head", "password": PASSWORD},
                          timeout=30)
        assert r.status_code == 200, r.text
        assert r.json()["role"] == "admin"
        auth = {"Authorization": "Bearer " + r.json()["token"]}

        def get(path, **params):
            r = requests.get(base + path, headers=auth, params=params, timeout=30)
            assert r.status_code == 200, r.text
            return r.json()

        a = Robot(tmp_path, f"ward-i-{domain}", domain)
        robots.append(a)
        b = Robot(tmp_path, f"ward-j-{domain}", domain, pseudonym=a.patient["pseudonym"])
        robots.append(b)
        pseudonym = a.patient["pseudonym"]
        done = [a.run_session(2), b.run_session(3)]
        wait_until(lambda: db.count("session_summaries") == 2, "both summaries")

        # Each patient's progress over both robots, oldest first, with the robot's figures.
        progress = get(f"/clinic/patients/{pseudonym}/progress")
        assert [(p["device_id"], p["session_id"]) for p in progress] == \
            [(a.device_id, done[0]["id"]), (b.device_id, done[1]["id"])]
        for p, cycles in zip(progress, (2, 3)):
            assert p["outcome"] == "completed" and p["repetitions"] == cycles, p
            assert p["rom_positive_deg"] > 0 and p["started_unix_s"] <= p["ended_unix_s"], p
        patients = get("/clinic/patients")
        assert [(p["patient_pseudonym"], p["sessions"], p["robots"]) for p in patients] == \
            [(pseudonym, 2, 2)]

        # Today's sessions across robots (UTC), and none on another day.
        today = get("/clinic/sessions")
        assert sorted((s["device_id"], s["outcome"]) for s in today) == \
            sorted([(a.device_id, "completed"), (b.device_id, "completed")])
        assert get("/clinic/sessions", day=str(time.time() - 3 * 86400)) == []
        bad = requests.get(base + "/clinic/sessions", headers=auth, params={"tz": "Mars/Base"},
                           timeout=30)
        assert bad.status_code == 400, bad.text

        # A robot killed is shown offline since its last heartbeat, its last state as it was.
        b.server.proc.send_signal(signal.SIGKILL)
        b.server.proc.wait(timeout=10)
        killed_at = time.time()
        wait_until(lambda: any(not r["online"] for r in get("/clinic/robots")),
                   "the killed robot offline in the view", timeout=20)
        shown = {r["device_id"]: r for r in get("/clinic/robots")}
        assert shown[a.device_id]["online"] and shown[a.device_id]["offline_since"] is None
        gone = shown[b.device_id]
        assert not gone["online"] and killed_at - 2 < gone["offline_since"] <= killed_at
        assert gone["session"]["id"] == done[1]["id"]
        assert gone["session"]["patient_pseudonym"] == pseudonym
        assert gone["session"]["state"] == "completed" and gone["state"]
        assert [r["device_id"] for r in get("/clinic/robots")] == [a.device_id, b.device_id]

        # Logged out, the token is dead.
        assert requests.post(base + "/auth/logout", headers=auth, timeout=10).status_code == 200
        assert requests.get(base + "/clinic/robots", headers=auth, timeout=10).status_code == 401
    finally:
        stats = stop_all(records, robots)
    assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()


def test_the_clinic_views_login_backs_off_like_the_tablets(db, tmp_path):
    accounts = tmp_path / "clinic-accounts.db"
    add_user(accounts, "nurse", "observer")
    records = Records(db, next_domain(), "--listen", "127.0.0.1:0", "--accounts", str(accounts))
    base = f"http://127.0.0.1:{records.view_port}/records/v1"
    try:
        codes = [requests.post(base + "/auth/login", json={"username": "nurse", "password": "x"},
                               timeout=30).status_code for _ in range(7)]
        # Five failures a minute per (user, address), then it waits (the tablet's rule).
        assert codes[:5] == [401] * 5 and 429 in codes[5:], codes
        r = requests.post(base + "/auth/login", json={"username": "nurse", "password": PASSWORD},
                          timeout=30)
        assert r.status_code == 429 and "wait" in r.json()["error"]["message"], r.text
    finally:
        records.stop()
