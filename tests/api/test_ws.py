"""WebSocket /api/v1/ws (JSON-RPC 2.0): tickets, origin, subscription with snapshot and
sequence numbers, several tablets, one controlling, the dead-man pause."""
import json
import os
import subprocess
import time

import pytest
import websocket

from conftest import ANKLED, SHORT_PLAN, call, connect, new_patient, ticket


def test_tickets_are_single_use_and_origins_checked(server, observer):
    t = ticket(observer)
    url = f"ws://127.0.0.1:{server.port}/api/v1/ws?ticket={t}"
    ws = websocket.create_connection(url, timeout=10)
    ws.close()
    with pytest.raises(websocket.WebSocketBadStatusException) as e:
        websocket.create_connection(url, timeout=10)
    assert e.value.status_code == 401
    with pytest.raises(websocket.WebSocketBadStatusException) as e:
        websocket.create_connection(f"ws://127.0.0.1:{server.port}/api/v1/ws", timeout=10)
    assert e.value.status_code == 401
    with pytest.raises(websocket.WebSocketBadStatusException) as e:
        websocket.create_connection(f"ws://127.0.0.1:{server.port}/api/v1/ws?ticket={ticket(observer)}",
                                    timeout=10, origin="http://evil.example")
    assert e.value.status_code == 403
    ws = websocket.create_connection(f"ws://127.0.0.1:{server.port}/api/v1/ws?ticket={ticket(observer)}",
                                     timeout=10, origin=f"http://127.0.0.1:{server.port}")
    assert call(ws, "ping")["result"] == "pong"
    ws.close()


def test_subscription_gives_a_snapshot_then_numbered_telemetry_at_the_rate(server, observer):
    ws = connect(server, observer)
    reply = call(ws, "subscribe", {"topics": ["telemetry"], "rate_hz": 20})
    assert reply["result"]["rate_hz"] == 20
    assert "state" in reply["result"]["snapshot"]
    t0 = time.time()
    msgs = []
    while time.time() - t0 < 2.0:
        m = json.loads(ws.recv())
        if m.get("method") == "telemetry":
            msgs.append(m["params"])
    seqs = [m["seq"] for m in msgs]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert 30 <= len(msgs) <= 45, len(msgs)  # 20 Hz for 2 s
    assert len(msgs[0]["force_n"]) == 3 and len(msgs[0]["displacement_mm"]) == 3
    assert call(ws, "subscribe", {"topics": ["weather"]}, id_=2)["error"]["code"] == -32602
    assert call(ws, "subscribe", {"topics": ["telemetry"], "rate_hz": 1000}, id_=3)["error"]["code"] == -32602
    assert call(ws, "frobnicate", id_=4)["error"]["code"] == -32601
    ws.send("not json")
    assert json.loads(ws.recv())["error"]["code"] == -32700
    ws.close()


def test_one_tablet_controls_and_its_silence_pauses_the_session(server, therapist, observer):
    therapist.make_ready()
    a = connect(server, therapist)
    b = connect(server, therapist)
    watcher = connect(server, observer)
    assert call(watcher, "take_control")["error"]["code"] == -32003
    assert call(a, "take_control")["result"]["controlling"] is True
    assert call(b, "take_control")["error"]["code"] == -32004
    call(watcher, "subscribe", {"topics": ["session", "safety"]})
    p = new_patient(therapist)
    sid = therapist.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=20)}).json()["id"]
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    for _ in range(6):  # keep-alives every 0.5 s: the session runs on
        time.sleep(0.5)
        assert call(a, "keepalive")["result"]["controlling"] is True
    assert therapist.get(f"/sessions/{sid}").json()["state"] == "running"
    a.close()  # the controlling tablet is gone: no more keep-alives
    t_lost = time.time()
    therapist.wait_session(sid, {"paused"}, timeout=5, keepalive=False)
    assert 1.5 < time.time() - t_lost < 3.5
    events = []
    deadline = time.time() + 3
    paused_seen = lambda: any(e.get("method") == "session" and e["params"].get("state") == "paused" for e in events)
    while time.time() < deadline and not (any(e.get("method") == "safety" for e in events) and paused_seen()):
        events.append(json.loads(watcher.recv()))
    safety = [e["params"] for e in events if e.get("method") == "safety"]
    assert safety and safety[0]["kind"] == "deadman" and safety[0]["action"] == "pause"
    assert any(e.get("method") == "session" and e["params"].get("state") == "paused" for e in events)
    # Another tablet takes over, keeps it alive, and the session goes on.
    assert call(b, "take_control")["result"]["controlling"] is True
    call(b, "keepalive")
    assert therapist.post(f"/sessions/{sid}/resume").status_code == 200
    assert therapist.post(f"/sessions/{sid}/stop").status_code == 200
    therapist.wait_session(sid, {"stopped"})
    call(b, "release_control")
    b.close()
    watcher.close()


def test_ten_tablets_at_once(server, observer):
    conns = [connect(server, observer) for _ in range(10)]
    for ws in conns:
        call(ws, "subscribe", {"topics": ["telemetry"], "rate_hz": 50})
    time.sleep(1.0)
    for ws in conns:
        got = 0
        ws.settimeout(2)
        while got < 20:
            if json.loads(ws.recv()).get("method") == "telemetry":
                got += 1
        ws.close()


def test_the_benchmark_client_runs_ten_clients_on_one_token(server, observer):
    # bench/http_load.sh's WebSocket step: ten clients of one login. The server keeps a token to
    # a few unused tickets at a time (docs/security.md), so the client takes them one by one.
    bench = os.path.join(os.path.dirname(ANKLED), "ankle-ws-latency")
    r = subprocess.run([bench, "--address", f"127.0.0.1:{server.port}", "--token", observer.token,
                        "--clients", "10", "--rate-hz", "50", "--seconds", "1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["clients"] == 10 and summary["samples_per_client_min"] > 0, summary
