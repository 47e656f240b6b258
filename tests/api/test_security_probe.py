"""Findings 1 to 6 of the outside security probe (issue 24, section 2), each reproduced against a
real ankled as the probe did it, as a regression test that fails on the code before the fix: a
WebSocket client that never reads, a login flood, one observer taking every ticket, token-less
requests filling the audit table, a WebSocket outliving its logout and its token, and
spreadsheet formulas through the audit export. Loads are bounded in count and time, on
127.0.0.x only (docs/security.md)."""
import csv
import io
import json
import os
import shutil
import socket
import sqlite3
import subprocess
import sys
import threading
import time

import requests
import websocket

from conftest import PASSWORDS, SHORT_PLAN, Client, Server, call, connect, new_patient, ticket

LOGIN_FLOOD = os.path.join(os.path.dirname(os.path.abspath(__file__)), "login_flood.py")
# What a daemon may grow by under the client that never reads (the probe saw 240-360 MB in 7 s).
RSS_BOUND_MB = 48
# The controlling tablet's keep-alive round trip during a login flood: well under the dead-man
# (2 s), loose enough for a loaded CI machine (the probe saw 1.2-2.5 s).
KEEPALIVE_BOUND_S = 0.5


class SourceAddress(requests.adapters.HTTPAdapter):
    """Requests from one loopback address, as from another tablet or gateway."""

    def __init__(self, address):
        self.address = address
        super().__init__()

    def init_poolmanager(self, *args, **kwargs):
        kwargs["source_address"] = (self.address, 0)
        super().init_poolmanager(*args, **kwargs)


def session_from(address):
    s = requests.Session()
    s.mount("http://", SourceAddress(address))
    return s


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def login_from(server, address, role):
    r = session_from(address).post(server.base + "/auth/login",
                                   json={"username": role, "password": PASSWORDS[role]}, timeout=20)
    return r


def closed_by_server(ws, within_s):
    """Whether the server closes `ws` within `within_s` (messages before the close are read)."""
    ws.settimeout(within_s)
    deadline = time.time() + within_s
    try:
        while time.time() < deadline:
            if ws.recv() == "":
                return True
    except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
        return True
    except websocket.WebSocketTimeoutException:
        return False
    return False


def test_finding_1_a_client_that_never_reads_is_closed_and_memory_stays_bounded(fresh_server):
    """`ping` with a 60 KB id, sent as fast as the socket takes it, never reading: the daemon
    kept every 60 KB answer (non-droppable messages were appended past the queue's bound)."""
    s = fresh_server
    observer = s.login("observer")
    before = rss_mb(s.proc.pid)
    url = f"ws://127.0.0.1:{s.port}/api/v1/ws?ticket={ticket(observer)}"
    # A small receive buffer: the server's answers back up at once.
    slow = websocket.create_connection(url, timeout=5,
                                       sockopt=((socket.SOL_SOCKET, socket.SO_RCVBUF, 4096),))
    frame = json.dumps({"jsonrpc": "2.0", "id": "x" * 60_000, "method": "ping"})
    peak, sent, closed = before, 0, False
    deadline = time.time() + 20
    while time.time() < deadline and peak - before < RSS_BOUND_MB:
        try:
            for _ in range(20):
                slow.send(frame)
                sent += 1
        except (websocket.WebSocketException, ConnectionError, OSError):
            closed = True  # the server hung up on the client that does not read
            break
        peak = max(peak, rss_mb(s.proc.pid))
    peak = max(peak, rss_mb(s.proc.pid))
    slow.close()
    print(f"RSS {before:.0f} -> {peak:.0f} MB after {sent} pings, closed: {closed}")
    assert peak - before < RSS_BOUND_MB, f"RSS {before:.0f} -> {peak:.0f} MB after {sent} pings"
    assert closed, f"the server still took pings after {sent} of them without closing"
    # The daemon serves on, and says why it closed the socket.
    assert observer.get("/device").status_code == 200
    assert "websocket_not_reading" in open(os.path.join(s.data_dir, "ankled.log")).read()
    # Reading clients: the id comes back up to 128 bytes; beyond, the request is refused.
    ws = connect(s, observer)
    assert call(ws, "ping", id_="i" * 128) == {"jsonrpc": "2.0", "id": "i" * 128, "result": "pong"}
    ws.send(json.dumps({"jsonrpc": "2.0", "id": "i" * 129, "method": "ping"}))
    answer = json.loads(ws.recv())
    assert answer["id"] is None and answer["error"]["code"] == -32600, answer
    ws.send(json.dumps({"jsonrpc": "2.0", "id": {"an": "object"}, "method": "ping"}))
    assert json.loads(ws.recv())["error"]["code"] == -32600
    ws.close()


def test_finding_2_a_login_flood_does_not_delay_the_controlling_tablets_keepalive(fresh_server):
    """24 threads logging in with changing user names (so the back-off per user and address
    never engaged) put argon2 on the light workers that also serve WebSocket messages: the
    controlling tablet's keep-alive took 1.2-2.5 s, past the dead-man, and the session paused.
    Here each thread comes from an address of its own, so only a global limit holds it."""
    s = fresh_server
    c = s.login("therapist")
    c.make_ready()
    p = new_patient(c)
    plan = dict(SHORT_PLAN, cycles=20)
    sid = c.post("/sessions", {"patient_id": p["id"], "plan": plan}).json()["id"]
    ws = connect(s, c)
    assert call(ws, "take_control", id_=1)["result"]["controlling"] is True
    assert c.post(f"/sessions/{sid}/start").status_code == 200
    flood = subprocess.Popen([sys.executable, LOGIN_FLOOD, "--port", str(s.port), "--threads", "24",
                              "--seconds", "9"], stdout=subprocess.PIPE, text=True)
    round_trips = []
    # Midway, a tablet at another address logs in (503 while a check runs: it retries as asked).
    tablet_login = {}

    def log_in_tablet():
        t0 = time.time()
        r = login_from(s, "127.0.0.2", "observer")
        while r.status_code == 503 and time.time() - t0 < 20:
            time.sleep(float(r.headers["Retry-After"]))
            r = login_from(s, "127.0.0.2", "observer")
        tablet_login.update(status=r.status_code, s=time.time() - t0, during=flood.poll() is None)

    tablet = threading.Thread(target=log_in_tablet)
    try:
        # The controlling tablet's keep-alives, from the start to the flood's end (5 a second:
        # the UI sends 1; the dead-man waits 2 s). Midway, another request.
        deadline = time.time() + 40  # the flood lasts 9 s; bounded whatever happens
        n, patients_s = 1, None
        while flood.poll() is None and time.time() < deadline:
            n += 1
            t0 = time.perf_counter()
            answer = call(ws, "keepalive", id_=n)
            round_trips.append(time.perf_counter() - t0)
            assert answer["result"]["controlling"] is True, answer
            if n == 10:
                tablet.start()
            if n == 20:
                t0 = time.perf_counter()
                assert c.get("/patients").status_code == 200
                patients_s = time.perf_counter() - t0
            time.sleep(0.2)
        session = c.get(f"/sessions/{sid}").json()
        state = session["state"]
        out, _ = flood.communicate(timeout=60)
        tablet.join(timeout=30)
    finally:
        if flood.poll() is None:
            flood.kill()
        flood.wait()
    summary = json.loads(out.strip().splitlines()[-1])
    answers = summary["answers"]
    c.post(f"/sessions/{sid}/stop")
    ws.close()
    worst = max(round_trips)
    assert patients_s is not None, "the flood ended before the GET"
    print(f"keep-alive round trip under the flood: max {worst * 1e3:.1f} ms over {len(round_trips)}, "
          f"GET /patients {patients_s * 1e3:.1f} ms, a tablet's login {tablet_login}; "
          f"the flood's answers: {answers}")
    assert worst < KEEPALIVE_BOUND_S, (f"keep-alive round trip up to {worst * 1e3:.0f} ms "
                                       f"(answers to the flood: {answers})")
    assert patients_s < KEEPALIVE_BOUND_S, patients_s
    assert state == "running", (f"the session is {state} after the flood "
                                f"({session['end_reason']}, {session['events']})")
    assert not summary["violations"], summary["violations"]
    assert sum(answers.values()) > 100, answers  # it was a flood
    # Each flooding address is refused busy about its allowance (30) and then waits (429 before
    # any check, 1 s doubling), so the lane is left to others.
    assert answers.get("429", 0) > 0 and answers.get("503", 0) <= 24 * 40, answers
    assert tablet_login.get("status") == 200, tablet_login
    # Legitimate logins get through once it is over (503 with Retry-After while the lane still
    # finishes the flood's last check).
    deadline = time.time() + 30
    r = login_from(s, "127.0.0.1", "observer")
    while r.status_code == 503 and time.time() < deadline:
        time.sleep(float(r.headers["Retry-After"]))
        r = login_from(s, "127.0.0.1", "observer")
    assert r.status_code == 200, r.text


def test_finding_2_one_address_spraying_names_waits_but_its_known_tablets_do_not(fresh_server):
    """The back-off counted per (user, address) only: with a new user name each time, one
    address could try names for ever without a wait."""
    s = fresh_server
    assert login_from(s, "127.0.0.5", "therapist").status_code == 200  # a tablet of this gateway
    http = session_from("127.0.0.5")
    codes = [http.post(s.base + "/auth/login", json={"username": f"guess{n}", "password": "nope-nope"},
                       timeout=20).status_code for n in range(30)]
    assert codes == [401] * 30, codes
    # The 30th failure makes the address wait 1 s: a new name, and a user who never logged in
    # from here, wait (answered at once, no password checked),
    r = http.post(s.base + "/auth/login", json={"username": "yet-another", "password": "nope-nope"}, timeout=20)
    assert r.status_code == 429 and "from this address" in r.json()["error"]["message"], r.text
    assert login_from(s, "127.0.0.5", "observer").status_code == 429
    # the tablet that logged in from this address before is not held up by the stranger,
    assert login_from(s, "127.0.0.5", "therapist").status_code == 200
    # and elsewhere nobody waits.
    assert login_from(s, "127.0.0.6", "observer").status_code == 200


def test_finding_3_one_user_cannot_take_every_websocket_ticket(fresh_server):
    """An observer asked for 1 005 tickets in 0.8 s; the therapist's next one was 429 and no
    tablet could open its WebSocket."""
    s = fresh_server
    observers = [s.login("observer") for _ in range(8)]
    granted = []
    for o in observers:
        codes = [o.post("/auth/ws-ticket").status_code for _ in range(150)]
        assert set(codes) <= {200, 429}, codes
        granted.append(codes.count(200))
    # At most 4 unused per login, 16 per user (of 1 000 on the server).
    assert granted == [4, 4, 4, 4, 0, 0, 0, 0], granted
    r = observers[0].post("/auth/ws-ticket")
    assert r.status_code == 429 and r.json()["error"]["code"] == "too_many_tickets"
    therapist = s.login("therapist")
    ws = connect(s, therapist)
    assert call(ws, "take_control")["result"]["controlling"] is True
    ws.close()


def audit_rows(admin):
    return admin.get("/audit", params={"limit": 10000}).json()


def test_finding_4_requests_without_a_login_add_at_most_a_row_a_minute(fresh_server):
    """3 000 token-less POSTs to a 180-character path added 3 000 rows to the append-only audit
    table (about 1 GB an hour from one connection, never prunable)."""
    s = fresh_server
    admin = s.login("admin")
    before = len(audit_rows(admin))
    path = s.base + "/" + "a" * 180
    http = session_from("127.0.0.7")
    for _ in range(3000):
        assert http.post(path, data="{}", timeout=20).status_code == 401
    after = audit_rows(admin)
    added = after[: len(after) - before]  # newest first
    assert len(added) <= 2, f"{len(added)} rows for 3 000 requests"
    assert added[-1]["address"] == "127.0.0.7" and added[-1]["outcome"] == "401 unauthorized", added
    # None is lost: closing the store writes the minute's count.
    s.stop()
    db = sqlite3.connect(os.path.join(s.data_dir, "ankled.db"))
    rows = db.execute("SELECT action, detail FROM audit WHERE address = '127.0.0.7'").fetchall()
    db.close()
    counted = sum(json.loads(d)["count"] for a, d in rows if a == "aggregate")
    assert len([a for a, _ in rows if a != "aggregate"]) + counted == 3000, rows


def test_finding_5_logout_closes_the_websockets_of_its_token(fresh_server):
    """After POST /auth/logout, REST answered 401 but the WebSocket opened before still took
    `take_control` and `keepalive` ({"controlling": true})."""
    s = fresh_server
    leaving, staying = s.login("therapist"), s.login("therapist")
    a, b = connect(s, leaving), connect(s, staying)
    assert call(a, "take_control", id_=1)["result"]["controlling"] is True
    assert leaving.post("/auth/logout").status_code == 200
    try:
        a.send(json.dumps({"jsonrpc": "2.0", "id": 2, "method": "keepalive"}))
        a.send(json.dumps({"jsonrpc": "2.0", "id": 3, "method": "take_control"}))
    except (websocket.WebSocketException, ConnectionError, OSError):
        pass  # already closed
    assert closed_by_server(a, 3), "the logged-out token's WebSocket is still open"
    # The other login's WebSocket is untouched, and control is free for it.
    assert call(b, "take_control", id_=4)["result"]["controlling"] is True
    b.close()


def server_side_states(port, client_port):
    """The TCP states of the server's end of one connection (ss, as root in the namespace)."""
    out = subprocess.run(["ss", "-tanH", f"( sport = :{port} and dport = :{client_port} )"],
                         capture_output=True, text=True, timeout=10).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def test_finding_5_logout_closes_even_a_websocket_that_does_not_read(fresh_server):
    """The closing handshake waits for the write in flight: a client that reads nothing would
    have kept its logged-out WebSocket, and its connection slot, open for ever."""
    s = fresh_server
    c = s.login("observer")
    url = f"ws://127.0.0.1:{s.port}/api/v1/ws?ticket={ticket(c)}"
    ws = websocket.create_connection(url, timeout=5, sockopt=((socket.SOL_SOCKET, socket.SO_RCVBUF, 4096),))
    client_port = ws.sock.getsockname()[1]
    ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "subscribe",
                        "params": {"topics": ["telemetry"], "rate_hz": 100}}))
    time.sleep(3)  # telemetry fills the buffers; the server's write waits
    assert server_side_states(s.port, client_port) == ["ESTAB"]
    assert c.post("/auth/logout").status_code == 200
    deadline = time.time() + 15
    while time.time() < deadline and server_side_states(s.port, client_port) == ["ESTAB"]:
        time.sleep(0.25)
    assert server_side_states(s.port, client_port) != ["ESTAB"], "the server kept the socket open"
    ws.sock.close()


def test_finding_5_a_websocket_closes_when_its_token_expires(tmp_path):
    """The WebSocket of an expired token kept working (REST answered 401)."""
    cfg = tmp_path / "short-tokens.toml"
    cfg.write_text("[server]\ntoken_lifetime_s = 60\n")  # the shortest allowed
    s = Server(extra=["--config", str(cfg)])
    s.add_users()
    s.start()
    try:
        r = requests.post(s.base + "/auth/login", timeout=20,
                          json={"username": "observer", "password": PASSWORDS["observer"]})
        c, expires_at = Client(s, r.json()["token"]), r.json()["expires_at"]
        ws = connect(s, c)
        assert call(ws, "subscribe", {"topics": ["telemetry"], "rate_hz": 1})["result"]
        time.sleep(max(0.0, expires_at - time.time() - 5))
        assert c.get("/device").status_code == 200  # not yet
        assert closed_by_server(ws, 10), "the WebSocket outlived its token"
        assert time.time() >= expires_at - 1.0
        assert c.get("/device").status_code == 401
    finally:
        s.stop()
        shutil.rmtree(s.data_dir, ignore_errors=True)


def test_finding_6_names_in_the_audit_export_are_no_formulas(fresh_server):
    """Login user names were not validated and went into the audit; `\\r=1+2` and
    `\\t=HYPERLINK(...)` came out of /audit.csv as live cells (only = + - @ were defused)."""
    s = fresh_server
    names = ["\r=1+2", "\t=HYPERLINK(\"http://evil.example\",\"x\")", "\n=2*3", "=cmd|' /C calc'!A0",
             "+1", "-2", "@SUM(1)", "a\u0000b"]
    for i, name in enumerate(names):
        # Each from an address of its own: the first request of an address is recorded as it is.
        r = session_from(f"127.0.0.{40 + i}").post(s.base + "/auth/login", timeout=20,
                                                   json={"username": name, "password": "whatever-1"})
        assert r.status_code == 401 and r.json()["error"]["code"] == "bad_credentials", r.text
    admin = s.login("admin")
    text = admin.get("/audit.csv").text
    rows = list(csv.reader(io.StringIO(text)))
    header, rows = rows[0], rows[1:]
    tried = [r for r in rows if r[header.index("address")].startswith("127.0.0.4")]
    assert len(tried) == len(names), tried
    for row in rows:
        for cell in row:
            assert not cell or cell[0] not in "=+-@\t\r\n", (cell, row)
    for row in tried:
        name = row[header.index("username")]
        assert not any(ord(ch) < 0x20 or ord(ch) == 0x7F for ch in name), repr(name)
