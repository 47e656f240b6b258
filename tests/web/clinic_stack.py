"""The clinic view's browser test's back end (tests/web/clinic_view_test.mjs): a PostgreSQL
cluster of its own (tests/clinic/pg.py), two robots on the simulated device on one DDS domain
and ankle-records with the view, started with the clinic suites' own helpers. Prints one JSON
line once all serve ({"view_port", "password", "robots": [{"device_id", "port" (its tablet's),
"pseudonym"}]}), then
obeys one command a line on stdin, answering each with a JSON line:
  session I N   robot I runs a session of N repetitions to its end → {"session": {...}}
  kill I        robot I killed (SIGKILL) → {"killed_at": Unix s}
  quit          everything stopped → {"stats": the service's counts}"""
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "clinic"))
import pg  # noqa: E402
from conftest import RECORDS, Database, Records, stop_all  # noqa: E402
from robots import Robot, next_domain  # noqa: E402

PASSWORD = "clinic-pass-1"


def main():
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="ankle-clinic-view-"))
    cluster = pg.Cluster()
    records, robots = None, []
    try:
        accounts = tmp / "clinic-accounts.db"
        r = subprocess.run([RECORDS, "--accounts", str(accounts), "user", "add", "head", "--role",
                            "admin", "--password-stdin"], input=PASSWORD + "\n",
                           capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
        domain = next_domain()
        records = Records(Database(cluster), domain, "--offline-after-s", "3", "--listen",
                          "127.0.0.1:0", "--accounts", str(accounts))
        robots.append(Robot(tmp, f"ward-a-{domain}", domain))
        robots.append(Robot(tmp, f"ward-b-{domain}", domain))
        print(json.dumps({"view_port": records.view_port, "password": PASSWORD,
                          "robots": [{"device_id": x.device_id, "port": x.server.port,
                                      "pseudonym": x.patient["pseudonym"]} for x in robots]}),
              flush=True)
        for line in sys.stdin:
            words = line.split()
            if words[:1] == ["session"]:
                done = robots[int(words[1])].run_session(int(words[2]))
                print(json.dumps({"session": done}), flush=True)
            elif words[:1] == ["kill"]:
                proc = robots[int(words[1])].server.proc
                proc.send_signal(signal.SIGKILL)
                proc.wait(timeout=10)
                print(json.dumps({"killed_at": time.time()}), flush=True)
            elif words[:1] == ["quit"]:
                break
        stats = stop_all(records, robots)
        records = None
        print(json.dumps({"stats": stats}), flush=True)
    finally:
        if records:
            stop_all(records, robots)
        cluster.stop()


if __name__ == "__main__":
    main()
