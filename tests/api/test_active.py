"""Active programs (docs/training-modes.md) through the REST API and the WebSocket on the simulated
device, through CAN: an isometric and an isokinetic session are created with their settings
(checked, errors naming the field), run to completion, and GET /sessions/{id} has each
contraction's or stroke's result with the side tested; the WebSocket carries the live torque,
target and phase, each result as it ends and the results at the end. The simulated patient does
not push here (the numbers with a pushing patient are tests/control/active_engine_test.cpp's):
the isometric peaks are near zero and the isokinetic speed is the set one."""
import json
import threading

from conftest import call, connect, new_patient


def create(client, patient, **active):
    return client.post("/sessions", {"patient_id": patient["id"], "active": active})


def test_settings_out_of_bounds_are_refused_naming_the_field(server, therapist):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20.0, "dorsiflexion": 15.0})
    r = create(therapist, p, mode="isometric", angle_deg=30.0)
    assert r.status_code == 422, r.text
    assert r.json()["error"]["field"] == "angle_deg"
    assert "patient's range" in r.json()["error"]["message"]
    r = create(therapist, p, mode="isokinetic", speed_deg_s=45.0)
    assert r.status_code == 422 and r.json()["error"]["field"] == "speed_deg_s", r.text
    r = create(therapist, p, mode="isokinetic", positive_stroke="sideways")
    assert r.status_code == 422 and r.json()["error"]["field"] == "positive_stroke", r.text
    r = create(therapist, p, mode="isometric", contraction_s="long")
    assert r.status_code == 400 and r.json()["error"]["field"] == "contraction_s", r.text
    r = create(therapist, p, mode="resistive")
    assert r.status_code == 422 and r.json()["error"]["field"] == "mode", r.text
    r = therapist.post("/sessions", {"patient_id": p["id"], "active": {"angle_deg": 5}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "mode", r.text


def watch(server, client):
    """A WebSocket subscribed to telemetry and session events, collecting them in a thread."""
    ws = connect(server, client)
    call(ws, "subscribe", {"topics": ["telemetry", "session"], "rate_hz": 20})
    seen = []
    stop = threading.Event()

    def read():
        ws.settimeout(0.5)
        while not stop.is_set():
            try:
                seen.append(json.loads(ws.recv()))
            except Exception:  # a time-out between messages, or the close
                continue

    t = threading.Thread(target=read, daemon=True)
    t.start()

    def done():
        stop.set()
        t.join(timeout=5)
        ws.close()
        return seen

    return done


def run(server, client, patient, **active):
    r = create(client, patient, **active)
    assert r.status_code == 201, r.text
    session = r.json()
    assert session["kind"] == active["mode"]
    assert session["active"]["mode"] == active["mode"]
    client.make_ready()
    done = watch(server, client)
    r = client.post(f"/sessions/{session['id']}/start")
    assert r.status_code == 200, r.text
    final = client.wait_session(session["id"], {"completed", "stopped", "aborted"}, timeout=120)
    return final, done()


def test_an_isometric_session_runs_end_to_end_and_stores_each_contraction(server, therapist):
    p = new_patient(therapist)
    final, seen = run(server, therapist, p, mode="isometric", side="left", angle_deg=5.0,
                      contractions_per_direction=1, contraction_s=1.0, rest_s=1.0)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["active"]["side"] == "left"
    results = final["active_results"]
    assert [r["sign"] for r in results] == [1, -1]
    for r in results:
        assert r["mode"] == "isometric"
        assert abs(r["angle_deg"] - 5.0) < 0.3
        assert r["angle_error_deg"] < 0.3
        assert abs(r["peak_nm"]) < 1.0, "a relaxed patient"
        assert r["at_device_limit"] is False
    live = [m["params"]["active"] for m in seen
            if m.get("method") == "telemetry" and m["params"].get("active")]
    assert {"tare", "contraction"} <= {a["phase"] for a in live}
    assert any(a["target"] == 5.0 for a in live)
    events = [m["params"] for m in seen if m.get("method") == "session"]
    assert [e["result"]["sign"] for e in events if e.get("event") == "active_result"] == [1, -1]
    [end] = [e for e in events if e.get("event") == "active"]
    assert end["mode"] == "isometric" and end["side"] == "left" and len(end["results"]) == 2


def test_an_isokinetic_session_moves_at_its_set_speed_and_stores_each_stroke(server, therapist):
    p = new_patient(therapist)
    final, _ = run(server, therapist, p, mode="isokinetic", side="right", speed_deg_s=15.0,
                   positive_deg=10.0, negative_deg=8.0, repetitions=1, rest_s=0.2,
                   negative_stroke="eccentric")
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    results = final["active_results"]
    assert [(r["sign"], r["contraction"]) for r in results] == [(1, "concentric"),
                                                                (-1, "eccentric")]
    for r in results:
        assert abs(r["mean_speed_deg_s"] - 15.0) <= 0.05 * 15.0, r
    listed = therapist.get(f"/sessions?patient_id={p['id']}").json()
    assert listed[0]["kind"] == "isokinetic" and listed[0]["active"]["side"] == "right"
