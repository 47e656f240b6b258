"""The installed ankled run as its unit would run it, inside a root the package was installed into
($ANKLE_ROOT, tests/package/in_root.sh), in a private loopback-only network namespace
(scripts/netns.sh): the unit's ExecStart and Environment read from the installed unit file, as
the user ankled, with the unit's umask, plus `--simulate --listen 127.0.0.1:PORT`. The REST
calls are tests/api/conftest.py's (and its contract checks of every response).

  installed_ankled.py session                   one session through REST; the UI served from
                                                /usr/share/ankled
  installed_ankled.py make-sessions RECORD N    N completed sessions; their ids to RECORD
  installed_ankled.py check-sessions RECORD     every recorded session still there, as it was
"""
import contextlib
import json
import os
import shlex
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time

import requests

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "api"))
import contract  # noqa: E402
from conftest import PASSWORDS, SHORT_PLAN, Server, free_port, new_patient  # noqa: E402

ROOT = os.environ["ANKLE_ROOT"]
UNIT = "/lib/systemd/system/ankled.service"
# The unit's specifiers this test resolves, as systemd does for a system service.
SPECIFIERS = {"%S": "/var/lib", "%%": "%"}


def unit_service_section():
    """The [Service] keys of the installed unit: key -> list of values in order."""
    keys, section = {}, None
    with open(ROOT + UNIT, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith(("#", ";")):
                continue
            if line.startswith("["):
                section = line
                continue
            if section == "[Service]":
                key, _, value = line.partition("=")
                keys.setdefault(key, []).append(value)
    return keys


def resolve(value):
    for spec, replacement in SPECIFIERS.items():
        value = value.replace(spec, replacement)
    assert "%" not in value, f"unit value with a specifier this test does not know: {value}"
    return value


def unit_command():
    """The unit's ExecStart as argv, and its user and environment (what systemd would set)."""
    service = unit_service_section()
    (exec_start,) = service["ExecStart"]
    argv = shlex.split(resolve(exec_start))
    (user,) = service["User"]
    env = {"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "HOME": "/var/lib/ankled", "USER": user,
           "LOGNAME": user}
    for assignment in service.get("Environment", []):
        for pair in shlex.split(resolve(assignment)):
            name, _, value = pair.partition("=")
            env[name] = value
    umask = int(service.get("UMask", ["0022"])[0], 8)
    return argv, user, env, umask


def as_unit_user(argv, **kw):
    """argv run in the root as the unit's user, with its environment and umask."""
    _, user, env, umask = unit_command()
    cmd = ["chroot", f"--userspec={user}:{user}", ROOT, "env", "-i",
           *[f"{k}={v}" for k, v in env.items()], *argv]
    return cmd, (lambda: os.umask(umask))


class InstalledServer(Server):
    """conftest's Server, but the process is the unit's command inside the root."""

    def __init__(self):
        super().__init__(data_dir=ROOT + "/var/lib/ankled")

    def add_users(self):
        argv, _, _, _ = unit_command()
        for role, password in PASSWORDS.items():
            cmd, umask = as_unit_user([argv[0], "user", "add", role, "--role", role,
                                       "--password-stdin", *argv[1:]])
            r = subprocess.run(cmd, input=password + "\n", capture_output=True, text=True,
                               timeout=60, preexec_fn=umask)
            assert r.returncode == 0 or "exists" in r.stderr, r.stderr

    def start(self):
        argv, _, _, _ = unit_command()
        self.port = free_port()
        cmd, umask = as_unit_user([*argv, "--simulate", "--listen", f"127.0.0.1:{self.port}"])
        self.log = open(os.path.join(ROOT, "tmp", "ankled.log"), "a")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log, text=True,
                                     preexec_fn=umask)
        line = self.proc.stdout.readline()
        if "tablet UI at http://127.0.0.1:" not in line:
            self.proc.wait(timeout=20)
            with open(os.path.join(ROOT, "tmp", "ankled.log"), encoding="utf-8") as f:
                raise AssertionError(f"installed ankled did not start: {line!r}\n{f.read()[-3000:]}")
        deadline = time.time() + 20
        while time.time() < deadline:
            try:
                if requests.get(self.base + "/health", timeout=1).status_code == 200:
                    return self
            except (requests.ConnectionError, requests.Timeout):
                time.sleep(0.05)
        raise AssertionError("installed ankled did not answer /health")


def run_session(therapist, patient):
    therapist.make_ready()
    r = therapist.post("/sessions", {"patient_id": patient["id"], "plan": SHORT_PLAN})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    r = therapist.post(f"/sessions/{sid}/start")
    assert r.status_code == 200, r.text
    s = therapist.wait_session(sid, {"completed", "aborted", "stopped"}, timeout=60)
    assert s["state"] == "completed", s
    assert len(s["repetitions"]) == SHORT_PLAN["cycles"], s
    return s


def started():
    server = InstalledServer()
    server.add_users()
    server.start()
    return server


def read_db(query):
    """The first row of `query` on the database, read from a copy (with its WAL), so that no
    file of root's appears in ankled's directory."""
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in ("", "-wal"):
            if os.path.exists(ROOT + "/var/lib/ankled/ankled.db" + suffix):
                shutil.copy(ROOT + "/var/lib/ankled/ankled.db" + suffix, tmp)
        with contextlib.closing(sqlite3.connect(os.path.join(tmp, "ankled.db"))) as db:
            return db.execute(query).fetchone()


def has_index(name):
    return read_db(f"SELECT name FROM sqlite_master WHERE type = 'index' AND name = '{name}'") \
        is not None


def schema_version():
    """The database's schema version (store.cpp's migrations)."""
    return read_db("SELECT version FROM schema_version")[0]


def check_no_contract_violations():
    assert not contract.violations, "contract violations:\n" + "\n".join(contract.violations[:20])


def cmd_session():
    server = started()
    try:
        therapist = server.login("therapist")
        # The tablet UI comes from the install: the source tree does not exist in the root.
        page = requests.get(f"http://127.0.0.1:{server.port}/", timeout=10)
        assert page.status_code == 200 and "<html" in page.text, page.status_code
        with open(ROOT + "/usr/share/ankled/web/index.html", encoding="utf-8") as f:
            assert page.text == f.read(), "GET / is not /usr/share/ankled/web/index.html"
        s = run_session(therapist, new_patient(therapist))
        print(f"installed_ankled: session {s['id']} {s['state']}, {len(s['repetitions'])} repetitions")
    finally:
        server.stop()
    db = ROOT + "/var/lib/ankled/ankled.db"
    mode = os.stat(db).st_mode & 0o777
    assert mode == 0o600, f"ankled.db is {oct(mode)}: the unit's UMask=0077 should make it 0600"
    check_no_contract_violations()


def session_view(s):
    """What an upgrade must keep of a session."""
    return {k: s[k] for k in ("id", "patient_id", "kind", "state", "plan", "created_at",
                              "started_at", "ended_at", "end_reason")} | {
        "repetitions": len(s["repetitions"])}


def cmd_make_sessions(record, count):
    server = started()
    try:
        therapist = server.login("therapist")
        patient = new_patient(therapist)
        kept = [session_view(run_session(therapist, patient)) for _ in range(int(count))]
    finally:
        server.stop()
    with open(record, "w", encoding="utf-8") as f:
        json.dump({"schema_version": schema_version(), "sessions": kept,
                   "had_index": has_index("safety_events_by_session")}, f)
    print(f"installed_ankled: {len(kept)} sessions made: {[s['id'] for s in kept]}, "
          f"schema version {schema_version()}")
    check_no_contract_violations()


def cmd_check_sessions(record):
    with open(record, encoding="utf-8") as f:
        recorded = json.load(f)
    kept = recorded["sessions"]
    assert kept, "nothing was recorded before the upgrade"
    server = started()
    try:
        observer = server.login("observer")
        for before in kept:
            r = observer.get(f"/sessions/{before['id']}")
            assert r.status_code == 200, (before["id"], r.text)
            assert session_view(r.json()) == before, (before, r.json())
        listed = {s["id"] for s in observer.get(f"/sessions?patient_id={kept[0]['patient_id']}").json()}
        assert {s["id"] for s in kept} <= listed, (kept, listed)
    finally:
        server.stop()
    before, after = recorded["schema_version"], schema_version()
    # The older package is this tree with the store's schema one version older
    # (ankled-previous-schema): the upgrade crosses the last migration.
    assert after == before + 1, f"schema version {before} before the upgrade, {after} after"
    assert not recorded.get("had_index"), "the older package's schema had the last index already"
    assert has_index("safety_events_by_session"), "the last migration's index is not there"
    print(f"installed_ankled: all {len(kept)} sessions there after the upgrade "
          f"(schema version {before} before, {after} after)")
    check_no_contract_violations()


if __name__ == "__main__":
    commands = {"session": cmd_session, "make-sessions": cmd_make_sessions,
                "check-sessions": cmd_check_sessions}
    commands[sys.argv[1]](*sys.argv[2:])
