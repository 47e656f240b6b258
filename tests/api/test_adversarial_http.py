"""Adversarial black-box tests of ankled's HTTP layer (docs/security.md): the e-stop never waits
(finding 3: e-stop to latched within 50 ms under slowloris, a flood, heavy previews and heavy
plan checks; slow connections make room, header deadline, bounded heavy queue; no token
needed; the reserve and the per-address limit: test_estop_lane.py), no forged log lines and no 500 from static files (finding 9), exactly one Host
(finding 11). Every load is bounded in connections and time; the loads run in their own
processes (load_gen.py) so that they do not slow the measuring one."""
import json
import os
import re
import socket
import subprocess
import sys
import threading
import time

import pytest
import requests
import websocket

from conftest import Server, new_patient

LOAD_GEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "load_gen.py")
ESTOP_BUDGET_S = 0.050
TRIALS = 5
# A 600 s hold at each end of the motion: a 20-minute plan per cycle.
HOLD_PLAN = {"profile": "blended", "motion": "plantarflexion_dorsiflexion", "amplitude_deg": 10.0,
             "omega_max_deg_s": 10.0, "ramp_s": 0.5, "cycles": 1, "hold_s": 600.0}


def raw(port, data, source="127.0.0.1", timeout=5.0):
    """Sends `data` on a new connection from `source`; returns (status or None, whole reply)."""
    with socket.socket() as s:
        s.settimeout(timeout)
        s.bind((source, 0))
        s.connect(("127.0.0.1", port))
        s.sendall(data)
        reply = b""
        try:
            while True:
                chunk = s.recv(65536)
                if not chunk:
                    break
                reply += chunk
                if b"\r\n\r\n" in reply:
                    head, _, body = reply.partition(b"\r\n\r\n")
                    m = re.search(rb"content-length:\s*(\d+)", head, re.I)
                    if m and len(body) >= int(m.group(1)):
                        break
        except (socket.timeout, ConnectionResetError):
            pass
    m = re.match(rb"HTTP/1\.[01] (\d{3})", reply)
    return (int(m.group(1)) if m else None), reply


def estop_request(token=None):
    auth = f"Authorization: Bearer {token}\r\n" if token else ""
    return (f"POST /api/v1/device/estop HTTP/1.1\r\nHost: 127.0.0.1\r\n{auth}"
            "Content-Length: 0\r\nConnection: close\r\n\r\n").encode()


class LatchWatch:
    """A WebSocket on the safety and telemetry topics: when the device latched (the wall-clock
    time of the first latched sample, as the daemon stamps it) and when this observer heard."""

    def __init__(self, server, client):
        ticket = client.post("/auth/ws-ticket").json()["ticket"]
        self.ws = websocket.create_connection(
            f"ws://127.0.0.1:{server.port}/api/v1/ws?ticket={ticket}", timeout=10)
        self.ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "subscribe",
                                 "params": {"topics": ["safety", "telemetry"], "rate_hz": 100}}))
        self.cond = threading.Condition()
        self.latched_at = None
        self.latched_unix = None
        self.latched = False
        self.armed_unix = 0.0
        self.running = True
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        while self.running:
            try:
                msg = json.loads(self.ws.recv())
            except Exception:  # closed at the end
                return
            now = time.monotonic()
            p = msg.get("params") or {}
            # A latched sample taken before arm() is the last latch's, still in flight on a
            # loaded machine: it says nothing of the e-stop about to be sent.
            fresh_latched_sample = msg.get("method") == "telemetry" and \
                p.get("latched") is True and p["sample_unix_s"] >= self.armed_unix
            latched = (msg.get("method") == "safety" and p.get("kind") == "estop") or \
                fresh_latched_sample
            if msg.get("method") == "telemetry":
                with self.cond:
                    self.latched = p.get("latched") is True
                    if fresh_latched_sample and self.latched_unix is None:
                        self.latched_unix = p["sample_unix_s"]
                        self.cond.notify_all()
            if latched:
                with self.cond:
                    if self.latched_at is None:
                        self.latched_at = now
                    self.cond.notify_all()

    def arm(self):
        with self.cond:
            self.latched_at = None
            self.latched_unix = None
            self.armed_unix = time.time()

    def wait(self, timeout):
        """(heard at, monotonic; latched at, wall clock), or None."""
        with self.cond:
            if not self.cond.wait_for(lambda: self.latched_unix is not None, timeout):
                return None
            return self.latched_at, self.latched_unix

    def close(self):
        self.running = False
        self.ws.close()


def unlatch(therapist, watch, deadline_s=10):
    """Resets the e-stop until the device is unlatched. The therapist is authenticated: under
    any of these loads the server must let them in (a connection closed under them is retried
    once on a new one)."""
    deadline = time.time() + deadline_s
    while True:
        try:
            d = therapist.get("/device")
        except requests.ConnectionError:
            d = therapist.get("/device")
        assert d.status_code == 200, f"an authenticated request was refused: {d.status_code} {d.text[:200]}"
        if not d.json()["latched"]:
            time.sleep(0.05)  # let telemetry catch up, so the next latch is a new one
            return
        r = therapist.post("/device/reset")
        assert r.status_code in (200, 409), r.text[:200]
        assert time.time() < deadline, "the e-stop could not be reset"
        time.sleep(0.02)


def measure_estops(server, therapist, watch, token, trials=TRIALS, while_=lambda: True):
    """E-stop on a new connection, `trials` times: [(response_s, latched_s, heard_s)], each
    from the moment the request was sent: its response, the device latched (the daemon's
    time of its first latched sample, which telemetry sends whatever the rate), this
    observer heard of it. A trial counts when `while_()` (the load is still on) holds as the
    e-stop is sent; the trials stop when it no longer does."""
    out = []
    for _ in range(trials):
        unlatch(therapist, watch)
        watch.arm()
        if not while_():
            break
        t0, w0 = time.monotonic(), time.time()
        status, reply = raw(server.port, estop_request(token))
        t_response = time.monotonic() - t0
        assert status == 200, reply[:300]
        seen = watch.wait(2.0)
        assert seen is not None, "the device never reported the e-stop"
        heard, latched_unix = seen
        out.append((t_response, latched_unix - w0, (heard or time.monotonic()) - t0))
    return out


def assert_fast(results, what):
    """The budget is the device's: request sent to drives latched. How soon a WebSocket
    observer hears of it on a loaded 2-core machine is printed, not part of it (it waited for
    at most 2 s above)."""
    assert results, f"{what}: no e-stop was measured under load"
    worst = max(l for _, l, _ in results)
    ms = lambda i: [round(r[i] * 1000, 1) for r in results]  # noqa: E731
    print(f"{what}: e-stop response {ms(0)} ms, latched {ms(1)} ms, observer heard {ms(2)} ms")
    assert worst < ESTOP_BUDGET_S, f"{what}: e-stop to latched took {worst * 1000:.1f} ms"


class Load:
    """load_gen.py in its own process (ended after each test, see stop_loads)."""
    running = []

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, LOAD_GEN, *args], stdout=subprocess.PIPE,
                                     text=True)
        Load.running.append(self.proc)

    def result(self):
        out, _ = self.proc.communicate(timeout=90)
        assert self.proc.returncode == 0
        return json.loads(out.strip().splitlines()[-1])


@pytest.fixture(autouse=True)
def stop_loads():
    """A failed test leaves no load behind for the next one."""
    yield
    for p in Load.running:
        if p.poll() is None:
            p.kill()
        p.wait()
    Load.running.clear()


@pytest.fixture(scope="module")
def srv():
    s = Server()
    s.add_users()
    s.start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def people(srv):
    return {role: srv.login(role) for role in ("therapist", "observer", "admin")}


@pytest.fixture
def watch(srv, people):
    w = LatchWatch(srv, people["observer"])
    yield w
    w.close()
    unlatch(people["therapist"], w)


def metric(client, name):
    for line in client.get("/metrics").text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise AssertionError(name + " missing")


# --- Finding 3: the e-stop never waits -----------------------------------------------------

@pytest.mark.parametrize("spread", [False, True], ids=["one_address", "many_addresses"])
def test_estop_latches_within_50_ms_under_200_slowloris_connections(srv, people, watch, spread):
    therapist, observer = people["therapist"], people["observer"]
    load = Load("slowloris", "--port", str(srv.port), "--connections", "200", "--seconds", "6",
                *(["--spread"] if spread else ["--source", "127.0.0.2"]))
    time.sleep(2.0)  # all 200 opened and dripping
    results = measure_estops(srv, therapist, watch, observer.token,
                             while_=lambda: load.proc.poll() is None)
    # Authenticated clients get in too.
    assert therapist.get("/device").status_code == 200
    stats = load.result()
    assert stats["opened"] >= 200, stats
    # 200 addresses fill every slot, one address its max_connections_per_address: either way
    # room was made by closing the oldest slow ones (test_estop_lane.py has the rest).
    assert metric(observer, "ankled_http_connections_evicted_total") > 0
    assert_fast(results, "slowloris " + ("200 addresses" if spread else "one address"))


def test_estop_latches_within_50_ms_under_a_flood_of_requests(srv, people, watch):
    load = Load("flood", "--port", str(srv.port), "--threads", "24", "--seconds", "5")
    time.sleep(1.0)
    results = measure_estops(srv, people["therapist"], watch, people["observer"].token,
                             while_=lambda: load.proc.poll() is None)
    stats = load.result()
    assert stats["responses"] > 1000, stats  # the flood was real
    assert_fast(results, f"flood ({stats['responses']} responses)")


def post_long(client, path, body):
    return client.s.post(client.server.base + path, json=body, timeout=120)


def run_concurrently(n, fn):
    """n threads running fn(); returns (threads, results list, in-flight counter function)."""
    results, lock = [], threading.Lock()

    def body():
        r = fn()
        with lock:
            results.append(r)

    threads = [threading.Thread(target=body, daemon=True) for _ in range(n)]
    for t in threads:
        t.start()
    return threads, results, lambda: sum(t.is_alive() for t in threads)


def test_estop_latches_within_50_ms_during_two_long_previews(srv, people, watch):
    observer = people["observer"]
    threads, results, in_flight = run_concurrently(
        2, lambda: post_long(observer, "/plans/preview", HOLD_PLAN))
    time.sleep(0.3)
    assert in_flight() == 2, "the previews ended before the e-stop: no load"
    results_estop = measure_estops(srv, people["therapist"], watch, observer.token,
                                   while_=lambda: in_flight() == 2)
    for t in threads:
        t.join(timeout=120)
    assert [r.status_code for r in results] == [200, 200], [r.text[:200] for r in results]
    assert_fast(results_estop, "two 600 s-hold previews")


def test_estop_latches_within_50_ms_during_two_heavy_session_plan_checks(srv, people, watch):
    therapist = people["therapist"]
    patient = new_patient(therapist)
    # cycles: 30 is a 10-hour plan; where plans are bounded (2 h), the longest one allowed.
    for cycles in (30, 5):
        plan = dict(HOLD_PLAN, cycles=cycles)
        threads, results, in_flight = run_concurrently(
            2, lambda: post_long(therapist, "/sessions",
                              {"patient_id": patient["id"], "plan": plan}))
        time.sleep(0.3)
        if in_flight() == 2:
            break
        for t in threads:
            t.join()
        assert all(r.status_code == 422 for r in results), [r.text[:200] for r in results]
    assert in_flight() == 2, "the plan checks ended before the e-stop: no load"
    results_estop = measure_estops(srv, therapist, watch, people["observer"].token,
                                   while_=lambda: in_flight() == 2)
    for t in threads:
        t.join(timeout=120)
    assert [r.status_code for r in results] == [201, 201], [r.text[:200] for r in results]
    assert_fast(results_estop, f"two POST /sessions with cycles: {cycles}")


def test_estop_needs_no_token_and_logs_the_address_and_the_user(srv, people, watch):
    therapist, observer = people["therapist"], people["observer"]
    # The invalid token's from an address of its own: an address without a valid token leaves
    # one audit row a minute, the rest counted (docs/security.md, "Audit log").
    for token, user, source in [(None, "-", "127.0.0.5"), (observer.token, "observer", "127.0.0.5"),
                                ("f" * 64, "?", "127.0.0.6")]:
        unlatch(therapist, watch)
        watch.arm()
        status, reply = raw(srv.port, estop_request(token), source=source)
        assert status == 200, reply
        assert watch.wait(2.0) is not None
        assert therapist.device()["latched"]
        time.sleep(0.05)
        log = open(os.path.join(srv.data_dir, "ankled.log")).read()
        assert re.search(rf"level=warn event=estop remote={re.escape(source)} user={re.escape(user)}\n",
                         log), log[-2000:]
    # Only POST stops.
    r = requests.get(srv.base + "/device/estop", timeout=5)
    assert r.status_code == 405
    # The audit log has them too, written after the answer: the user named where a token was.
    deadline = time.time() + 5
    while True:
        entries = [e for e in people["admin"].get("/audit").json()
                   if e["action"] == "POST /api/v1/device/estop" and e["address"] in ("127.0.0.5", "127.0.0.6")]
        if len(entries) >= 3 or time.time() > deadline:
            break
        time.sleep(0.1)
    assert sorted(e["username"] for e in entries[:3]) == ["-", "?", "observer"], entries[:3]
    assert all(e["outcome"] == "200" for e in entries[:3])


def server_with(tmp_path, text):
    cfg = tmp_path / "http.toml"
    cfg.write_text("[server]\n" + text)
    s = Server(data_dir=str(tmp_path / "data"), extra=["--config", str(cfg)])
    os.makedirs(s.data_dir, exist_ok=True)
    s.add_users()
    return s.start()


def test_slow_connections_make_room_for_health_tokens_and_the_estop(tmp_path):
    # What the reserve serves, and the per-address limit: test_estop_lane.py.
    s = server_with(tmp_path, "max_connections = 4\nreserved_connections = 2\n"
                              "max_connections_per_address = 100\n")
    try:
        observer = s.login("observer")
        observer.s.close()
        # Four idle connections fill the general slots.
        held = [socket.create_connection(("127.0.0.1", s.port), timeout=5) for _ in range(4)]
        time.sleep(0.3)
        # Each newcomer closes the one that has waited longest for a request header.
        status, reply = raw(s.port, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n")
        assert status == 200, reply
        status, _ = raw(s.port, f"GET /api/v1/device HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer "
                                f"{observer.token}\r\nConnection: close\r\n\r\n".encode())
        assert status == 200
        status, _ = raw(s.port, estop_request())
        assert status == 200
        held[0].settimeout(2)
        assert held[0].recv(100) == b"", "the longest-waiting connection was not closed"
        held[3].settimeout(0.5)
        with pytest.raises(socket.timeout):
            held[3].recv(100)  # the newest is kept: at most three needed closing
        for h in held:
            h.close()
    finally:
        s.stop()


def test_a_slow_header_is_cut_at_the_header_deadline(tmp_path):
    s = server_with(tmp_path, "header_timeout_s = 2\n")
    try:
        with socket.create_connection(("127.0.0.1", s.port), timeout=5) as c:
            t0 = time.monotonic()
            c.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n")
            closed = False
            while time.monotonic() - t0 < 6:
                try:
                    c.sendall(b"X-Slow: a\r\n")  # one line every 0.2 s keeps a per-read timer happy
                except OSError:
                    closed = True
                    break
                c.settimeout(0.2)
                try:
                    if c.recv(100) == b"":
                        closed = True
                        break
                except socket.timeout:
                    pass
            elapsed = time.monotonic() - t0
        assert closed and elapsed < 3.0, f"a header still open after {elapsed:.1f} s"
    finally:
        s.stop()


def test_the_heavy_queue_is_bounded_and_answers_503_with_retry_after(tmp_path):
    s = server_with(tmp_path, "heavy_workers = 1\nheavy_queue = 1\n")
    try:
        observer = s.login("observer")
        # Four at once: one runs, one waits, two are refused. A shorter hold keeps it quick.
        threads, results, in_flight = run_concurrently(
            4, lambda: post_long(observer, "/plans/preview", dict(HOLD_PLAN, hold_s=60.0)))
        for t in threads:
            t.join(timeout=120)
        codes = sorted(r.status_code for r in results)
        assert codes.count(200) >= 2 and codes.count(503) >= 1, codes
        busy = [r for r in results if r.status_code == 503][0]
        assert busy.headers["Retry-After"] == "1" and busy.json()["error"]["code"] == "busy"
        # Light routes were not in that queue.
        assert observer.get("/device").status_code == 200
    finally:
        s.stop()


# --- Finding 9: no forged log lines, no 500 from static files ----------------------------

STRUCTURED = re.compile(r'^ts=\S+ level=(info|warn|error) event=[a-z_]+( [a-z_][a-z0-9_]*=("([^"\\]|\\.)*"|[^ "=\\]+))*$')


def test_a_path_cannot_forge_a_log_line_nor_cause_a_500(srv):
    target = "/%0aankled:%20emergency%20stop%20by%20admin%0a" + "b" * 300
    status, reply = raw(srv.port, f"GET {target} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    assert status == 404, reply[:300]
    for odd in ["/" + "a" * 300, "/%00", "/%ff%fe", "/a/%2e%2e/%2e%2e/etc/passwd", "/%7f",
                "/" + "a/" * 100 + "x" * 250, "/..%2f..%2fetc/passwd", "/web/../../x"]:
        status, reply = raw(srv.port, f"GET {odd} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        assert status in (400, 404), (odd, reply[:200])
    status, _ = raw(srv.port, f"GET /{'b' * 5000} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    assert status == 414
    time.sleep(0.1)
    lines = open(os.path.join(srv.data_dir, "ankled.log")).read().splitlines()
    assert not any(l.startswith("ankled: emergency stop") for l in lines)
    assert lines and all(STRUCTURED.match(l) for l in lines), \
        [l for l in lines if not STRUCTURED.match(l)][:5]


# --- Finding 11 (part): exactly one Host ---------------------------------------------------

def test_requests_need_exactly_one_host_header(srv):
    health = "GET /api/v1/health HTTP/{v}\r\n{h}Connection: close\r\n\r\n"
    assert raw(srv.port, health.format(v="1.1", h="").encode())[0] == 400
    assert raw(srv.port, health.format(v="1.1", h="Host: a\r\nHost: b\r\n").encode())[0] == 400
    assert raw(srv.port, health.format(v="1.0", h="Host: a\r\nHost: a\r\n").encode())[0] == 400
    assert raw(srv.port, health.format(v="1.1", h="Host: a\r\n").encode())[0] == 200
    assert raw(srv.port, health.format(v="1.0", h="").encode())[0] == 200  # optional before 1.1
