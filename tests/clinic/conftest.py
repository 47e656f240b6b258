"""Fixtures of the clinic records suites (docs/clinic.md): a PostgreSQL cluster per test module,
a fresh database per test, `ankle-records` processes on it, and a test's clinic of robots."""
import os
import re
import signal
import subprocess
import time

import pytest

import pg
from robots import Robot, next_domain

BIN_DIR = os.path.dirname(os.environ.get(
    "ANKLED_BIN", os.path.join(os.path.dirname(__file__), "../../build/bin/ankled")))
RECORDS = os.environ.get("ANKLE_RECORDS_BIN", os.path.join(BIN_DIR, "ankle-records"))


@pytest.fixture(scope="module")
def cluster():
    c = pg.Cluster()
    yield c
    c.stop()


class Database:
    def __init__(self, cluster):
        self.cluster = cluster
        self.name = cluster.new_database()
        self.conninfo = cluster.conninfo(self.name)

    def rows(self, sql):
        return self.cluster.psql(self.name, sql)

    def value(self, sql):
        rows = self.rows(sql)
        assert len(rows) == 1 and len(rows[0]) == 1, rows
        return rows[0][0]

    def count(self, table, where="true"):
        return int(self.value(f"SELECT count(*) FROM {table} WHERE {where}"))


@pytest.fixture
def db(cluster):
    return Database(cluster)


class Records:
    """An ankle-records process on `db`; stats() parses the line it writes when it stops."""

    def __init__(self, db, domain, *extra):
        self.db = db
        self.proc = subprocess.Popen([RECORDS, "--database", db.conninfo, "--dds-domain",
                                      str(domain), *extra], stderr=subprocess.PIPE, text=True)
        self.lines = []
        self.view_port = None
        for _ in range(50):
            line = self.proc.stderr.readline()
            self.lines.append(line)
            m = re.search(r"clinic view at http://127\.0\.0\.1:(\d+)/", line)
            if m:
                self.view_port = int(m.group(1))
            if "listening on domain" in line or not line:
                break
        assert "listening on domain" in line, "".join(self.lines)
        self.stats = None

    def stop(self, sig=signal.SIGTERM):
        if self.proc.stderr.closed:
            return self.stats
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(timeout=30)
        rest = self.proc.stderr.read()
        self.proc.stderr.close()
        self.lines.extend(rest.splitlines(keepends=True))
        m = re.search(r"stopped: (.*)", rest)
        if m:
            self.stats = {k: int(v) for v, k in
                          (p.strip().split(" ")[::-1] for p in m.group(1).split(","))}
        return self.stats

    def stderr(self):
        return "".join(self.lines)


def stop_all(records, robots):
    """Stops the service, then the robots (a killed one too: its Server.stop only tidies up);
    the service's stop line's counts."""
    stats = records.stop()
    for robot in robots:
        robot.stop()
    return stats


@pytest.fixture
def clinic(tmp_path, db):
    """The test's domain, its records service (clinic["records"], replaceable) and robots."""
    c = {"domain": next_domain(), "robots": [], "tmp_path": tmp_path}
    c["records"] = Records(db, c["domain"])
    yield c
    stop_all(c["records"], c["robots"])


def robot(clinic, name, **kw):
    """A robot of the test's clinic (stopped with it), its device id named after `name`."""
    r = Robot(clinic["tmp_path"], f"{name}-{clinic['domain']}", clinic["domain"], **kw)
    clinic["robots"].append(r)
    return r


def wait_until(predicate, what, timeout=60):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"never: {what}")
