"""Robots for the clinic suites: real `ankled` processes on the simulated device (tests/api's
Server), each with a device id of its own on the test's DDS domain."""
import importlib.util
import itertools
import os
import shutil
import sqlite3
import sys

_API = os.path.join(os.path.dirname(__file__), "..", "api")
sys.path.insert(0, _API)
# tests/api's conftest under a name of its own: this directory has a conftest too.
_spec = importlib.util.spec_from_file_location("api_conftest", os.path.join(_API, "conftest.py"))
api = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(api)

SHORT_PLAN = api.SHORT_PLAN
# As tests/api/test_dds.py: at or below 100, so that RTPS ports stay below the ephemeral range.
_domains = itertools.cycle(range(1 + os.getpid() % 40, 101))


def next_domain():
    return next(_domains)


class Robot:
    def __init__(self, tmp_path, device_id, domain, security_dir=None, pseudonym=None,
                 config=""):
        """`config`: more of the robot's configuration file (after its [dds] table)."""
        self.device_id = device_id
        self.pseudonym = pseudonym
        cfg = tmp_path / f"{device_id}.toml"
        cfg.write_text(f'[device]\nid = "{device_id}"\n[dds]\ndomain_id = {domain}\n' +
                       (f'security = "{security_dir}"\n' if security_dir else "") + config)
        self.server = api.Server(data_dir=str(tmp_path / device_id),
                                 extra=["--config", str(cfg)])
        self._boot(fresh=True)

    def _boot(self, fresh):
        if fresh:
            os.makedirs(self.server.data_dir, exist_ok=True)
            self.server.add_users()
        self.server.start()
        self.therapist = self.server.login("therapist")
        if fresh and self.pseudonym:
            # The clinic may have brought the patient from another robot already (docs/clinic.md,
            # "Patients across robots"): that one is the patient here too.
            r = self.therapist.post("/patients", {"pseudonym": self.pseudonym,
                                                  "display_name": "Test"})
            if r.status_code == 409:
                r = self.therapist.get("/patients")
                self.patient = next(p for p in r.json() if p["pseudonym"] == self.pseudonym)
            else:
                assert r.status_code == 201, r.text
                self.patient = r.json()
        elif fresh:
            self.patient = api.new_patient(self.therapist)

    def restart(self):
        """The same robot started again: the same database."""
        self.server.stop()
        self._boot(fresh=False)

    def reimage(self):
        """The robot re-installed from scratch: a new, empty database (the same device id)."""
        self.server.stop()
        shutil.rmtree(self.server.data_dir)
        self._boot(fresh=True)

    def store_instance(self):
        db = sqlite3.connect(os.path.join(self.server.data_dir, "ankled.db"))
        try:
            return db.execute("SELECT uuid FROM store_instance").fetchone()[0]
        finally:
            db.close()

    def outbox_size(self):
        """The records not yet acknowledged by the records service (docs/clinic.md)."""
        db = sqlite3.connect(os.path.join(self.server.data_dir, "ankled.db"), timeout=10)
        try:
            return db.execute("SELECT count(*) FROM outbox").fetchone()[0]
        finally:
            db.close()

    def outbox_seqs(self):
        db = sqlite3.connect(os.path.join(self.server.data_dir, "ankled.db"), timeout=10)
        try:
            return db.execute("SELECT coalesce(max(seq), 0) FROM sqlite_sequence "
                              "WHERE name = 'outbox'").fetchone()[0]
        finally:
            db.close()

    def start_session(self, cycles):
        self.therapist.make_ready()
        r = self.therapist.post("/sessions", {"patient_id": self.patient["id"],
                                              "plan": dict(SHORT_PLAN, cycles=cycles)})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        assert self.therapist.post(f"/sessions/{sid}/start").status_code == 200
        return sid

    def run_session(self, cycles):
        sid = self.start_session(cycles)
        return self.therapist.wait_session(sid, ("completed",), timeout=90)

    def session(self, sid):
        return self.therapist.get(f"/sessions/{sid}").json()

    def stop(self):
        self.server.stop()
