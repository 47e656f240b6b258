"""The e-stop gets through whatever other clients do (issue 24, section 1; docs/security.md, "The
e-stop gets through"): header-less sockets from the e-stop's own address (150 and 1 000),
unfinished bodies from five other addresses, every slot held by valid WebSockets; the pieces
that make it so (eviction at the per-address limit, the short deadline and small pool of
unauthenticated bodies, a reserve for the e-stop and /health only). Each load is bounded in
connections and time and runs in its own process (load_gen.py); sources are 127.0.0.x inside the
private network namespace (scripts/netns.sh). The bound asserted is loose (500 ms), so that it
holds on a loaded CI machine; the latency itself is measured by bench/estop_latency.py."""
import socket
import time

import pytest
import websocket

from conftest import Server, ticket
from test_adversarial_http import (LatchWatch, Load, estop_request, raw, server_with,  # noqa: F401
                                   stop_loads, unlatch)

BOUND_S = 0.5
TRIALS = 3


@pytest.fixture(scope="module")
def srv():
    s = Server()
    s.add_users()
    s.start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def people(srv):
    return {role: srv.login(role) for role in ("therapist", "observer")}


@pytest.fixture
def watch(srv, people):
    w = LatchWatch(srv, people["observer"])
    yield w
    w.close()
    unlatch(people["therapist"], w)


def estops_get_through(srv, people, watch, load, source="127.0.0.1", also_health=False):
    """TRIALS e-stops from `source` while `load` runs: each answers 200 within BOUND_S and the
    device reports latched within BOUND_S of the request (and /health answers too, when asked)."""
    for _ in range(TRIALS):
        assert load.proc.poll() is None, "the load ended before the e-stop"
        unlatch(people["therapist"], watch)
        watch.arm()
        t0, w0 = time.monotonic(), time.time()
        status, reply = raw(srv.port, estop_request(), source=source)
        answered_s = time.monotonic() - t0
        assert status == 200, reply[:300]
        seen = watch.wait(2.0)
        assert seen is not None, "the device never reported the e-stop"
        latched_s = seen[1] - w0
        print(f"e-stop from {source}: answered in {answered_s * 1000:.1f} ms, latched in "
              f"{latched_s * 1000:.1f} ms")
        assert answered_s < BOUND_S and latched_s < BOUND_S, (answered_s, latched_s)
        assert people["therapist"].device()["latched"]
        if also_health:
            t0 = time.monotonic()
            status, reply = raw(srv.port, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n"
                                          b"Connection: close\r\n\r\n", source=source)
            assert status == 200 and time.monotonic() - t0 < BOUND_S, reply[:300]


@pytest.mark.parametrize("sockets", [150, 1000])
def test_estop_gets_through_header_less_sockets_from_its_own_address(srv, people, watch, sockets):
    # One byte a second of a header that never ends, from the address the e-stop comes from
    # (a clinic's NAT or Wi-Fi gateway). The load process raises its own descriptor limit.
    load = Load("slowloris", "--port", str(srv.port), "--connections", str(sockets),
                "--seconds", "12", "--source", "127.0.0.1", "--drip-s", "1", "--byte")
    time.sleep(3.0)
    estops_get_through(srv, people, watch, load)
    stats = load.result()
    assert stats["opened"] >= sockets, stats


def test_estop_and_health_get_through_unfinished_bodies_from_five_addresses(srv, people, watch):
    # 31 logins from each of 127.0.0.2-6 announcing 100 000 bytes and sending one a second.
    sources = ",".join(f"127.0.0.{i}" for i in range(2, 7))
    load = Load("bodies", "--port", str(srv.port), "--connections", "155", "--seconds", "12",
                "--source", sources, "--drip-s", "1")
    time.sleep(3.0)
    estops_get_through(srv, people, watch, load, source="127.0.0.7", also_health=True)
    stats = load.result()
    assert stats["opened"] >= 155, stats


def login_head(length, token=None):
    auth = f"Authorization: Bearer {token}\r\n" if token else ""
    return (f"POST /api/v1/auth/login HTTP/1.1\r\nHost: x\r\n{auth}Content-Type: application/json\r\n"
            f"Content-Length: {length}\r\n\r\n").encode()


def closed_within(sock, seconds):
    """Whether the server closes `sock` within `seconds` (whatever it answers before)."""
    sock.settimeout(0.2)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            if sock.recv(4096) == b"":
                return True
        except socket.timeout:
            pass
        except ConnectionResetError:
            return True
    return False


def test_an_unauthenticated_body_has_a_short_deadline_a_known_tokens_body_the_usual(srv, people):
    body = b'{"username":"nobody","password":"wrong-password"}'
    stranger = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
    known = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
    try:
        stranger.sendall(login_head(len(body)) + body[:1])
        known.sendall(login_head(len(body), people["observer"].token) + body[:1])
        t0 = time.monotonic()
        assert closed_within(stranger, 8.0), "an unauthenticated body held its slot past 8 s"
        assert 3.0 < time.monotonic() - t0 < 8.0
        # The known token's body may take its time (30 s): still open, and it is answered.
        time.sleep(max(0.0, 7.5 - (time.monotonic() - t0)))
        known.sendall(body[1:])
        known.settimeout(5)
        assert known.recv(4096).startswith(b"HTTP/1.1 401"), "the slow body was not answered"
    finally:
        stranger.close()
        known.close()


def test_unauthenticated_bodies_have_a_small_pool_whose_oldest_makes_room(srv, people):
    # Sixteen unfinished bodies fill the pool; the seventeenth closes the oldest, not itself.
    held = [socket.create_connection(("127.0.0.1", srv.port), timeout=5) for _ in range(17)]
    try:
        for s in held:
            s.sendall(login_head(100000) + b"{")
            time.sleep(0.02)  # in this order
        assert closed_within(held[0], 2.0), "the oldest unfinished body was not closed"
        assert not closed_within(held[-1], 0.5)
        # A login that sends its body at once still goes through.
        r = people["observer"].server.login("observer")
        assert r.token
    finally:
        for s in held:
            s.close()


def ws_from(port, client, source):
    """A WebSocket from `source` (an authenticated tablet: never closed for room). The ticket
    first: a socket that has sent nothing yet is the first to be closed for room."""
    url = f"ws://127.0.0.1:{port}/api/v1/ws?ticket={ticket(client)}"
    sock = socket.socket()
    sock.bind((source, 0))
    sock.connect(("127.0.0.1", port))
    return websocket.create_connection(url, timeout=10, socket=sock)


def device_request(token):
    return (f"GET /api/v1/device HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\n"
            "Connection: close\r\n\r\n").encode()


def test_with_every_slot_held_by_websockets_a_get_is_a_clear_503_and_the_estop_works(tmp_path):
    s = server_with(tmp_path, "max_connections = 4\nreserved_connections = 2\n"
                              "max_connections_per_address = 100\n")
    sockets = []
    try:
        therapist = s.login("therapist")
        tablets = [ws_from(s.port, therapist, "127.0.0.1") for _ in range(4)]
        therapist.s.close()  # its idle keep-alive connection would be closed for room anyway
        time.sleep(0.2)
        status, reply = raw(s.port, device_request(therapist.token))
        assert status == 503 and b"too_many_connections" in reply, reply
        assert b"only the e-stop and the health check" in reply and b"Retry-After: 1" in reply, reply
        status, reply = raw(s.port, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n")
        assert status == 200, reply
        status, reply = raw(s.port, estop_request())
        assert status == 200, reply
        # Header-less sockets fill the reserve too: a newcomer closes the longest waiting.
        sockets = [socket.create_connection(("127.0.0.1", s.port), timeout=5) for _ in range(2)]
        time.sleep(0.2)
        status, reply = raw(s.port, estop_request())
        assert status == 200, reply
        assert closed_within(sockets[0], 2.0), "the longest-waiting reserved socket was not closed"
        for ws in tablets:
            ws.close()
        time.sleep(0.3)
        # The WebSockets gone, the e-stop latched, and a token gets in again.
        status, reply = raw(s.port, device_request(therapist.token))
        assert status == 200 and b'"latched":true' in reply, reply[:400]
    finally:
        for c in sockets:
            c.close()
        s.stop()


def test_at_the_per_address_limit_the_address_own_waiting_sockets_make_room(tmp_path):
    s = server_with(tmp_path, "max_connections_per_address = 3\n")
    held = []
    try:
        observer = s.login("observer")
        observer.s.close()
        for _ in range(3):
            c = socket.socket()
            c.bind(("127.0.0.3", 0))
            c.connect(("127.0.0.1", s.port))
            held.append(c)
        time.sleep(0.2)
        status, reply = raw(s.port, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n",
                            source="127.0.0.3")
        assert status == 200, reply
        assert closed_within(held[0], 2.0), "the address's longest-waiting socket was not closed"
        # Three WebSockets from one address: nothing of it may be closed; a GET is a clear
        # 503 there, the e-stop is not.
        tablets = [ws_from(s.port, observer, "127.0.0.4") for _ in range(3)]
        status, reply = raw(s.port, device_request(observer.token), source="127.0.0.4")
        assert status == 503 and b"this address" in reply, reply
        status, reply = raw(s.port, estop_request(), source="127.0.0.4")
        assert status == 200, reply
        status, _ = raw(s.port, device_request(observer.token), source="127.0.0.5")
        assert status == 200  # other addresses are not affected
        for ws in tablets:
            ws.close()
    finally:
        for c in held:
            c.close()
        s.stop()
