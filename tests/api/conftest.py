"""Black-box tests of a real `ankled` on 127.0.0.1 (docs/api.md). Each server the tests need is
started here, on a free port with its own data directory; run inside a private network
namespace by scripts/netns.sh (docs/dds.md)."""
import atexit
import os
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import tempfile
import time
import uuid

import json

import pytest
import requests
import websocket

import contract

# Every HTTP response and WebSocket message of every test is checked against docs/openapi.json
# and docs/ws-schema.json (tests/api/contract.py).
contract.install()

ANKLED = os.environ.get("ANKLED_BIN", os.path.join(os.path.dirname(__file__), "../../build/bin/ankled"))
PASSWORDS = {"admin": "admin-pass-1", "therapist": "therapist-pass-1", "observer": "observer-pass-1"}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def add_users_with_cli(data_dir):
    for role, password in PASSWORDS.items():
        r = subprocess.run([ANKLED, "user", "add", role, "--role", role, "--password-stdin",
                            "--data-dir", data_dir], input=password + "\n",
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr


def new_store_instance(db_path):
    """A copied database is the same robot's (its store instance, docs/clinic.md): a copy made
    to save the accounts' hashing gets an instance of its own, as a fresh database would. The
    store's triggers that keep the instance are taken from the database itself, set aside for
    the change and put back as they were."""
    con = sqlite3.connect(db_path)
    with con:
        triggers = con.execute("SELECT name, sql FROM sqlite_master WHERE type = 'trigger' "
                               "AND tbl_name = 'store_instance'").fetchall()
        for name, _ in triggers:
            con.execute(f'DROP TRIGGER "{name}"')
        con.execute("UPDATE store_instance SET uuid = ?", (str(uuid.uuid4()),))
        for _, sql in triggers:
            con.execute(sql)
    con.close()


# On a loaded 2-core VM the host takes a vCPU away for ~100 ms now and then (docs/can.md, "Timing
# on a loaded host"). Stalled that long as a whole, ankled and its in-process simulator end a
# session as `master_loss`: the nodes' heartbeat consumer (150 ms) finds the master silent, as
# real drives would. Tests that are not about that time-out run with it at STALL_CONSUMER_MS (a
# whole-daemon stall of 200 ms then leaves a session running; 300 ms ends it as heartbeat_loss,
# the master's own consumer of the nodes); a configuration that sets it keeps its own
# (test_master_loss.py).
STALL_CONSUMER_MS = 500
_CONSUMER_KEY = "master_heartbeat_consumer_ms"


_stall_config_dir = []
atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _stall_config_dir])


def stall_tolerant(args):
    """ankled's `args` with the nodes' consumer time at STALL_CONSUMER_MS: their --config file's
    copy with it under [device] (or a file of its own), unless the file sets it. The copies live
    in a directory of their own, not the data directory (a test may mount over that one)."""
    if not _stall_config_dir:
        _stall_config_dir.append(tempfile.mkdtemp(prefix="ankled-stall-config-"))
    config_dir = tempfile.mkdtemp(dir=_stall_config_dir[0])
    args = list(args)
    line = f"{_CONSUMER_KEY} = {STALL_CONSUMER_MS}  # tests/api/conftest.py: stall_tolerant\n"
    if "--config" in args:
        at = args.index("--config") + 1
        with open(args[at]) as f:
            text = f.read()
        if re.search(rf"^\s*{_CONSUMER_KEY}\s*=", text, re.M):
            return args
        if re.search(r"^\[device\][ \t]*$", text, re.M):
            text = re.sub(r"^\[device\][ \t]*\n", lambda m: m.group(0) + line, text, count=1,
                          flags=re.M)
        else:
            text += "\n[device]\n" + line
        path = os.path.join(config_dir, "stall-tolerant-" + os.path.basename(args[at]))
        args[at] = path
    else:
        text = "[device]\n" + line
        path = os.path.join(config_dir, "stall-tolerant.toml")
        args += ["--config", path]
    with open(path, "w") as f:
        f.write(text)
    return args


# The data directory with PASSWORDS' accounts that Server.add_users copies (one per run).
_users_template = []
atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _users_template])


class Server:
    def __init__(self, data_dir=None, extra=(), scheme="http", verify=True, prefix=(),
                 tolerate_stalls=True):
        self.prefix = list(prefix)  # e.g. a private mount namespace around ankled
        self.tolerate_stalls = tolerate_stalls  # stall_tolerant(); False: ankled's own default
        self.data_dir = data_dir or tempfile.mkdtemp(prefix="ankled-test-")
        self.port = None
        self.proc = None
        self.extra = list(extra)
        self.scheme = scheme
        self.verify = verify  # for https: the CA file the client trusts

    @property
    def base(self):
        return f"{self.scheme}://127.0.0.1:{self.port}/api/v1"

    def add_users(self):
        """The three accounts of PASSWORDS. `ankled user add` makes them once per run (hashing a
        password takes it about a second on a loaded machine); a new data directory after that
        starts from a copy of that database, one that has a database already gets them made."""
        fresh = not os.listdir(self.data_dir)
        if fresh and _users_template:
            shutil.copy2(os.path.join(_users_template[0], "ankled.db"), self.data_dir)
            new_store_instance(os.path.join(self.data_dir, "ankled.db"))
            return
        add_users_with_cli(self.data_dir)
        if fresh and os.listdir(self.data_dir) == ["ankled.db"]:
            template = tempfile.mkdtemp(prefix="ankled-users-")
            shutil.copy2(os.path.join(self.data_dir, "ankled.db"), template)
            _users_template.append(template)

    def start(self, health=200):
        """Starts ankled and waits until /health answers `health` (503: a device refused at
        boot, which ankled goes on serving)."""
        self.port = free_port()
        self.log = open(os.path.join(self.data_dir, "ankled.log"), "a")
        extra = stall_tolerant(self.extra) if self.tolerate_stalls else self.extra
        self.proc = subprocess.Popen([*self.prefix, ANKLED, "--data-dir", self.data_dir, "--listen",
                                      f"127.0.0.1:{self.port}", *extra],
                                     stdout=subprocess.PIPE, stderr=self.log, text=True)
        line = self.proc.stdout.readline()
        assert f"tablet UI at {self.scheme}://127.0.0.1:" in line, line
        deadline = time.time() + 20
        while time.time() < deadline:
            try:
                if requests.get(self.base + "/health", timeout=1, verify=self.verify).status_code == health:
                    return self
            except (requests.ConnectionError, requests.Timeout):  # still starting, or a busy machine
                time.sleep(0.05)
        raise RuntimeError("ankled did not answer")

    def stop(self, sig=signal.SIGTERM):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(timeout=20)
        if self.proc and self.proc.stdout:
            self.proc.stdout.close()
        self.proc = None
        keep = os.environ.get("ANKLE_TEST_KEEP_LOGS")
        if keep:  # ANKLE_TEST_KEEP_LOGS=DIR keeps each daemon log (a trip's inputs) after the test
            os.makedirs(keep, exist_ok=True)
            shutil.copy2(os.path.join(self.data_dir, "ankled.log"),
                         os.path.join(keep, f"ankled-{os.getpid()}-{self.port}.log"))

    def login(self, role):
        r = requests.post(self.base + "/auth/login",
                          json={"username": role, "password": PASSWORDS[role]}, timeout=10,
                          verify=self.verify)
        assert r.status_code == 200, r.text
        return Client(self, r.json()["token"])


class Client:
    def __init__(self, server, token):
        self.server = server
        self.token = token
        self.s = requests.Session()
        self.s.trust_env = False  # else REQUESTS_CA_BUNDLE would override verify
        self.s.verify = server.verify
        self.s.headers["Authorization"] = "Bearer " + token

    def get(self, path, **kw):
        return self.s.get(self.server.base + path, timeout=20, **kw)

    def post(self, path, body=None, **kw):
        return self.s.post(self.server.base + path, json=body, timeout=20, **kw)

    def patch(self, path, body=None, **kw):
        return self.s.patch(self.server.base + path, json=body, timeout=20, **kw)

    def device(self):
        r = self.get("/device")
        assert r.status_code == 200
        return r.json()

    def wait_device(self, state, timeout=15):
        deadline = time.time() + timeout
        while time.time() < deadline:
            d = self.device()
            if d["state"] == state:
                return d
            time.sleep(0.05)
        raise AssertionError(f"device never reached {state}: {self.device()}")

    def keepalive(self):
        """Feeds the session's dead-man, as the controlling tablet would (therapists only)."""
        return self.post("/device/keepalive")

    def wait_session(self, sid, states, timeout=30, keepalive=True):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if keepalive:
                self.keepalive()
            s = self.get(f"/sessions/{sid}").json()
            if s["state"] in states:
                return s
            time.sleep(0.05)
        raise AssertionError(f"session {sid} never reached {states}: {self.get(f'/sessions/{sid}').json()}")

    def make_ready(self):
        d = self.device()
        if d["state"] == "ready":
            return
        if d["latched"]:
            r = self.post("/device/reset")
            assert r.status_code == 200, r.text
        r = self.post("/device/home")
        assert r.status_code == 200, r.text
        self.wait_device("ready")


SHORT_PLAN = {"profile": "blended", "motion": "plantarflexion_dorsiflexion", "amplitude_deg": 5.0,
              "omega_max_deg_s": 10.0, "ramp_s": 0.3, "cycles": 1}


@pytest.fixture(autouse=True)
def _contract_checked():
    """Fails a test whose contract violations were swallowed (by a thread, or a broad except)."""
    del contract.violations[:]
    yield
    found = list(contract.violations)
    del contract.violations[:]
    if found:
        pytest.fail("contract violations (docs/openapi.json, docs/ws-schema.json):\n" + "\n".join(found[:20]))


@pytest.fixture(scope="module")
def server():
    s = Server()
    s.add_users()
    s.start()
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)


@pytest.fixture
def fresh_server():
    s = Server()
    s.add_users()
    s.start()
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)


@pytest.fixture(scope="module")
def therapist(server):
    return server.login("therapist")


@pytest.fixture(scope="module")
def observer(server):
    return server.login("observer")


@pytest.fixture(scope="module")
def admin(server):
    return server.login("admin")


_patients = [0]


def new_patient(client, **extra):
    _patients[0] += 1
    body = {"pseudonym": f"P-{os.getpid()}-{_patients[0]}", "display_name": "Test"}
    body.update(extra)
    r = client.post("/patients", body)
    assert r.status_code == 201, r.text
    return r.json()


def ticket(client):
    r = client.post("/auth/ws-ticket")
    assert r.status_code == 200
    return r.json()["ticket"]


def connect(server, client, **kw):
    url = f"ws://127.0.0.1:{server.port}/api/v1/ws?ticket={ticket(client)}"
    return websocket.create_connection(url, timeout=10, **kw)


def call(ws, method, params=None, id_=1):
    ws.send(json.dumps({"jsonrpc": "2.0", "id": id_, "method": method, "params": params or {}}))
    while True:
        msg = json.loads(ws.recv())
        if msg.get("id") == id_:
            return msg
