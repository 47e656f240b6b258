"""Active programs (docs/training-modes.md) through the REST API and the WebSocket on the simulated
device, through CAN: isometric, isokinetic, isotonic, assist-as-needed and active-ROM sessions are
created with their settings (checked, errors naming the field), run to completion, and
GET /sessions/{id} has each contraction's, stroke's, plan cycle's or direction's result with the
side tested; the WebSocket carries the live torque, target and phase (and the admittance's
stiffness and observer energy), each result as it ends and the results at the end. The simulated
patient does not push here (the numbers with a pushing patient are
tests/control/active_engine_test.cpp's and admittance_engine_test.cpp's): the isometric peaks are
near zero, the isokinetic speed is the set one, the isotonic foot stays in its dead band."""
import json
import threading
import time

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
        # The session's end event follows its last state: wait for it before closing.
        deadline = time.time() + 10
        while time.time() < deadline and not any(
                m.get("method") == "session" and m["params"].get("event") == "active" for m in seen):
            time.sleep(0.05)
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
    assert end["motion"] == "plantarflexion_dorsiflexion"
    assert end["summary"]["positive"]["count"] == 1 and end["summary"]["negative"]["count"] == 1
    # Each contraction's torque-time curve: 1 s, a point each 50 ms, at the angle held.
    for r in results:
        curve = r["curve"]
        assert 18 <= len(curve) <= 21, len(curve)
        assert curve[0]["t_s"] == 0.0 and 0.9 <= curve[-1]["t_s"] <= 1.0
        assert all(abs(p["angle_deg"] - 5.0) < 0.3 and abs(p["torque_nm"]) < 1.0 for p in curve)
    summary = final["active_summary"]
    assert summary["positive"]["count"] == 1 and summary["negative"]["count"] == 1
    assert summary["agonist_antagonist_ratio"] is None, "no ratio of a relaxed patient's noise"


def test_an_isometric_session_at_several_angles_contracts_at_each_in_turn(server, therapist):
    """Issue 27's "at one or more angles": `angles_deg` holds each in turn, the zero taken again
    at each; every contraction is stored with the angle it was held at."""
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20.0, "dorsiflexion": 15.0})
    for bad, status, words in (({"angle_deg": 4.0, "angles_deg": [5.0]}, 422, "the first of"),
                               ({"angles_deg": [1, 2, 3, 4, 5, 6]}, 422, "1 to 5 angles"),
                               ({"angles_deg": []}, 422, "1 to 5 angles"),
                               ({"angles_deg": [5, "x"]}, 400, "array of numbers"),
                               ({"angles_deg": 5}, 400, "array of numbers"),
                               ({"angles_deg": [5, 30]}, 422, "patient's range")):
        r = create(therapist, p, mode="isometric", **bad)
        assert r.status_code == status, (bad, r.text)
        err = r.json()["error"]
        assert err["field"] == "angles_deg" and words in err["message"], (bad, err)
    final, seen = run(server, therapist, p, mode="isometric", angles_deg=[5.0, -4.0, 8.0],
                      contractions_per_direction=1, contraction_s=1.0, rest_s=1.0)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["active"]["angles_deg"] == [5.0, -4.0, 8.0]
    assert final["active"]["angle_deg"] == 5.0
    results = final["active_results"]
    assert [r["sign"] for r in results] == [1, -1] * 3
    for r, want in zip(results, (5.0, 5.0, -4.0, -4.0, 8.0, 8.0)):
        assert abs(r["angle_deg"] - want) < 0.3, (r["angle_deg"], want)
        assert r["angle_error_deg"] < 0.3
        assert all(abs(q["angle_deg"] - want) < 0.3 for q in r["curve"]), (want, [q["angle_deg"] for q in r["curve"]], [x["angle_deg"] for x in results])
    live = [m["params"]["active"] for m in seen
            if m.get("method") == "telemetry" and m["params"].get("active")]
    targets = [a["target"] for a in live if a["phase"] == "contraction"]
    assert [t for i, t in enumerate(targets) if i == 0 or t != targets[i - 1]] == [5.0, -4.0, 8.0]
    assert final["active_summary"]["positive"]["count"] == 3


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
        # The stroke's torque-angle curve, from one end of the range to the other in the
        # stroke's direction, a point each 0.25 degrees or more.
        angles = [p["angle_deg"] for p in r["curve"]]
        start, end = (-8.0, 10.0) if r["sign"] > 0 else (10.0, -8.0)
        assert abs(angles[0] - start) < 0.5 and abs(angles[-1] - end) < 0.5, angles
        steps = [r["sign"] * (b - a) for a, b in zip(angles, angles[1:])]
        assert min(steps) >= 0.24 and len(angles) >= 60, (min(steps), len(angles))
        times = [p["t_s"] for p in r["curve"]]
        assert times == sorted(times) and times[-1] <= r["duration_s"] + 0.05
    summary = final["active_summary"]
    assert summary["positive"]["count"] == 1 and summary["negative"]["count"] == 1
    assert summary["positive"]["work_j"] == results[0]["work_j"]
    listed = therapist.get(f"/sessions?patient_id={p['id']}").json()
    assert listed[0]["kind"] == "isokinetic" and listed[0]["active"]["side"] == "right"


def test_an_active_sessions_csv_has_its_planned_and_measured_columns(server, therapist):
    p = new_patient(therapist)
    final, _ = run(server, therapist, p, mode="isometric", angle_deg=-4.0,
                   contractions_per_direction=1, contraction_s=1.0, rest_s=1.0,
                   directions="positive")
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    r = therapist.get(f"/sessions/{final['id']}/telemetry.csv")
    assert r.status_code == 200, r.text
    lines = r.text.strip().split("\n")
    header = lines[0].split(",")
    assert header[-3:] == ["phase", "push_sign", "planned_speed_deg_s"], header
    rows = [dict(zip(header, line.split(","))) for line in lines[1:]]
    held = [row for row in rows if row["phase"] == "contraction"]
    assert 40 <= len(held) <= 55, len(held)  # 1 s at 50 Hz
    for row in held:
        assert row["push_sign"] == "1"
        assert abs(float(row["planned_angle_deg"]) + 4.0) < 1e-6
        assert abs(float(row["measured_angle_deg"]) + 4.0) < 0.3
        assert abs(float(row["patient_torque_nm"])) < 1.0
    assert {"tare", "contraction", "returning"} <= {row["phase"] for row in rows}


def test_admittance_settings_below_their_stability_bounds_are_refused_naming_the_field(
        server, therapist):
    p = new_patient(therapist)
    r = create(therapist, p, mode="isotonic", inertia_kg_m2=0.01)
    assert r.status_code == 422 and r.json()["error"]["field"] == "inertia_kg_m2", r.text
    assert "at least" in r.json()["error"]["message"]
    r = create(therapist, p, mode="active_rom", damping_nm_s_rad=0.5)
    assert r.status_code == 422 and r.json()["error"]["field"] == "damping_nm_s_rad", r.text
    r = create(therapist, p, mode="assist_as_needed")
    assert r.status_code == 422 and r.json()["error"]["field"] == "plan", r.text
    r = create(therapist, p, mode="assist_as_needed", plan=PLAN, max_stiffness_nm_rad=5000)
    assert r.status_code == 422 and r.json()["error"]["field"] == "max_stiffness_nm_rad", r.text


PLAN = {"profile": "blended", "amplitude_deg": 8.0, "omega_max_deg_s": 8.0, "ramp_s": 1.0,
        "cycles": 1}


def live_of(seen):
    return [m["params"]["active"] for m in seen
            if m.get("method") == "telemetry" and m["params"].get("active")]


def test_an_isotonic_session_holds_a_relaxed_foot_in_its_dead_band(server, therapist):
    p = new_patient(therapist)
    final, seen = run(server, therapist, p, mode="isotonic", side="left", resist_nm=5.0,
                      duration_s=5.0)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["active_results"] == [], "no push, no stroke"
    live = live_of(seen)
    assert "interactive" in {a["phase"] for a in live}
    assert all(abs(a["target"]) < 0.5 for a in live if a["phase"] == "interactive")
    assert all(a["energy_j"] > -0.05 for a in live)
    # The session's CSV: every row of the exercise has the set resistance beside the patient's
    # torque (the push that must exceed it), those outside it neither.
    r = therapist.get(f"/sessions/{final['id']}/telemetry.csv")
    assert r.status_code == 200, r.text
    lines = r.text.strip().split("\n")
    header = lines[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in lines[1:]]
    pushing = [row for row in rows if row["phase"] == "interactive"]
    assert len(pushing) >= 0.9 * 5.0 * 50, len(pushing)  # 5 s at 50 Hz
    for row in pushing:
        assert float(row["resistance_nm"]) == 5.0, row
        assert abs(float(row["patient_torque_nm"])) < 1.0, row  # relaxed: inside the dead band
    assert all(row["resistance_nm"] == "" for row in rows if row["phase"] == ""), "outside"


def test_an_assist_as_needed_session_completes_its_plan_with_a_relaxed_patient(server, therapist):
    p = new_patient(therapist)
    final, seen = run(server, therapist, p, mode="assist_as_needed", side="right", plan=PLAN)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["active"]["plan"]["amplitude_deg"] == 8.0
    [cycle] = final["active_results"]
    assert cycle["mode"] == "assist_as_needed"
    assert cycle["tracking_max_deg"] <= 1.0, cycle
    assert 0.0 <= cycle["patient_share"] <= 1.0
    assert cycle["stiffness_min_nm_rad"] <= cycle["stiffness_max_nm_rad"] <= 400.0
    assert any(a["stiffness_nm_rad"] > 0 for a in live_of(seen))


def test_an_active_rom_session_reports_each_direction_beside_the_passive_rom(server, therapist):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20.0, "dorsiflexion": 15.0})
    final, _ = run(server, therapist, p, mode="active_rom", attempt_s=2.0)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    results = final["active_results"]
    assert [r["sign"] for r in results] == [1, -1]
    assert [r["passive_rom_deg"] for r in results] == [20.0, 15.0]
    for r in results:
        assert r["active_rom_deg"] < 1.0, "a relaxed patient does not move the foot"


def test_a_double_tap_of_start_runs_one_active_session_and_refuses_the_second_in_words(
        server, therapist):
    """Adversarial (issue 27): Start tapped twice at once on an isometric session starts it once,
    the second tap refused in words; the one session runs and stops."""
    from test_adversarial import fire
    p = new_patient(therapist)
    r = create(therapist, p, mode="isometric", angle_deg=5.0, contractions_per_direction=1,
               contraction_s=1.0, rest_s=10.0, directions="positive")
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    therapist.make_ready()
    first, second = fire(lambda: therapist.post(f"/sessions/{sid}/start"),
                         lambda: therapist.post(f"/sessions/{sid}/start"))
    codes = sorted([first.status_code, second.status_code])
    assert codes == [200, 409], (first.text, second.text)
    refused = first if first.status_code == 409 else second
    assert refused.json()["error"]["code"] == "wrong_state", refused.text
    assert refused.json()["error"]["message"], "said in words"
    assert therapist.device()["session"]["id"] == sid, "one session"
    r = therapist.post(f"/sessions/{sid}/stop")
    assert r.status_code == 200, r.text
    final = therapist.wait_session(sid, {"completed", "stopped", "aborted"}, timeout=30)
    assert final["state"] == "stopped" and final["end_reason"] == "stop", final["end_reason"]
