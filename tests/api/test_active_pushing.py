"""Active programs with a simulated patient who pushes all the time (a 0.25 Hz sinusoid of
12 N·m on plantar-/dorsiflexion, as web.active's [device.sim_patient]; issue 27's adversarial
pass), through REST on the daemon's simulated device, through CAN: relaxed for the program's
zero (rest_s, 3 s from each start), an isokinetic session at 10 °/s completes at its set speed,
stroke by stroke, with no safety event (the supervisor's active bounds replace the passive
reactions that effort triggers; docs/safety.md), and so do the modes the push moves the foot in
(isotonic, assist-as-needed, active ROM), their results showing the push; with no lead-in the patient pushes through the
zero, and the session is refused: it stops without a stroke, end_reason not_at_rest, through
REST and the WebSocket (docs/training-modes.md, "The zero at rest")."""
import os
import signal
import time
import shutil
import tempfile

import pytest

from conftest import Server, new_patient
from test_active import PLAN, create, run

SINUSOID = ("[device.sim_patient.plantarflexion_dorsiflexion]\n"
            "kind = \"sinusoid\"\ntorque_nm = 12.0\nfrequency_hz = 0.25\n")
LEAD_IN = "[device.sim_patient]\nrest_s = 3.0\n"


def server_with(text):
    config_dir = tempfile.mkdtemp(prefix="ankled-pushing-")
    config = os.path.join(config_dir, "pushing.toml")
    with open(config, "w") as f:
        f.write(text)
    s = Server(extra=["--config", config])
    s.add_users()
    s.start()
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)
    shutil.rmtree(config_dir, ignore_errors=True)


@pytest.fixture(scope="module")
def pushing_server():
    yield from server_with(LEAD_IN + SINUSOID)


@pytest.fixture(scope="module")
def restless_server():
    yield from server_with(SINUSOID)


@pytest.mark.parametrize("negative_stroke", ["concentric", "eccentric"])
def test_isokinetic_at_10_deg_s_completes_while_the_patient_pushes(pushing_server, negative_stroke):
    therapist = pushing_server.login("therapist")
    p = new_patient(therapist)
    final, _ = run(pushing_server, therapist, p, mode="isokinetic", side="left", speed_deg_s=10.0,
                   positive_deg=8.0, negative_deg=8.0, repetitions=3, rest_s=0.5,
                   negative_stroke=negative_stroke)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert [e["kind"] for e in final["events"]] == [], final["events"]
    results = final["active_results"]
    assert [r["sign"] for r in results] == [1, -1] * 3
    for r in results:
        assert abs(r["mean_speed_deg_s"] - 10.0) <= 0.05 * 10.0, r
    assert max(abs(r["peak_nm"]) for r in results) > 5.0, "the patient pushed"


# The admittance modes, where the push moves the foot: (settings, what the results must show).
ADMITTANCE = {
    # 12 N·m of push against 5 N·m of resistance moves the foot both ways, stroke by stroke.
    "isotonic": dict(resist_nm=5.0, positive_deg=8.0, negative_deg=8.0, repetitions=2,
                     duration_s=30.0),
    "assist_as_needed": dict(plan=PLAN),
    "active_rom": dict(attempt_s=3.0),
}


@pytest.mark.parametrize("mode", list(ADMITTANCE))
def test_admittance_modes_complete_while_the_patient_pushes(pushing_server, mode):
    """Each mode in which the patient moves the foot ends as planned with the push on all the
    time, with no safety event (the admittance's bounds replace the passive reactions), and its
    results show the push: strokes each way, the patient's share of the work, an active range."""
    therapist = pushing_server.login("therapist")
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20.0, "dorsiflexion": 15.0})
    final, _ = run(pushing_server, therapist, p, mode=mode, side="right", **ADMITTANCE[mode])
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert [e["kind"] for e in final["events"]] == [], final["events"]
    results = final["active_results"]
    assert results and all(r["mode"] == mode for r in results), results
    if mode == "isotonic":
        assert {r["sign"] for r in results} == {1, -1}, results
        for r in results:
            assert r["work_j"] > 0 and abs(r["furthest_deg"]) >= 3.0, r
            assert abs(r["furthest_deg"]) <= 8.0 + 0.3, "within its range's ends"
    elif mode == "assist_as_needed":
        [cycle] = results
        assert 0.0 < cycle["patient_share"] <= 1.0, cycle
        assert cycle["patient_work_j"] > 0, cycle
        # The patient led: K went down from its maximum (400 N·m/rad, fully assisted).
        assert cycle["stiffness_min_nm_rad"] < cycle["stiffness_max_nm_rad"] <= 400.0, cycle
    else:
        assert [r["sign"] for r in results] == [1, -1]
        assert max(r["active_rom_deg"] for r in results) > 1.0, "the push moved the foot"
        for r in results:
            assert r["active_rom_deg"] <= r["passive_rom_deg"], r


def test_a_patient_pushing_through_the_zero_is_refused_in_words(restless_server):
    therapist = restless_server.login("therapist")
    p = new_patient(therapist)
    final, seen = run(restless_server, therapist, p, mode="isokinetic", side="left",
                      speed_deg_s=10.0, positive_deg=8.0, negative_deg=8.0, repetitions=1)
    assert final["state"] == "stopped", (final["end_reason"], final["events"])
    assert final["end_reason"] == "not_at_rest"
    assert final["stopped_by"] == ""
    assert final["active_results"] == [], "no stroke on a wrong zero"
    assert [e["kind"] for e in final["events"]] == [], final["events"]
    live = [m["params"]["active"] for m in seen
            if m.get("method") == "telemetry" and m["params"].get("active")]
    assert "tare" in {a["phase"] for a in live}
    assert "stroke" not in {a["phase"] for a in live}
    [end] = [m["params"] for m in seen
             if m.get("method") == "session" and m["params"].get("event") == "active"]
    assert end["end_reason"] == "not_at_rest" and end["results"] == []
    # The device is ready for the next start (no latch, nothing to reset).
    assert therapist.device()["latched"] is False


def test_reset_and_home_from_the_active_ranges_wall_while_the_patient_pushes(pushing_server):
    """The foot stopped at its virtual wall (an e-stop there, as the tablet's stop button) with
    the patient pushing on: Reset & home through REST as the tablet does brings it back to
    neutral, slowly (within homing's 10 °/s), and the device is ready again."""
    therapist = pushing_server.login("therapist")
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 8.0, "dorsiflexion": 8.0})
    r = therapist.post("/sessions", {"patient_id": p["id"], "active": {
        "mode": "active_rom", "attempt_s": 6.0, "damping_nm_s_rad": 4.0, "inertia_kg_m2": 0.3}})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    # The walls are 1° inside the limits less the 0.5° margin: 6.5° either way.
    deadline = time.time() + 60
    while abs(therapist.device()["measured_pose_deg"][0]) < 6.2:
        assert time.time() < deadline, "the patient never pushed the foot to its wall"
        assert therapist.get(f"/sessions/{sid}").json()["state"] == "running"
        therapist.keepalive()
        time.sleep(0.05)
    assert therapist.post("/device/estop").status_code == 200
    therapist.wait_device("aborted")
    at = therapist.device()["measured_pose_deg"][0]
    assert abs(at) > 6.0, at
    assert therapist.post("/device/reset").status_code == 200
    assert therapist.post("/device/home").status_code == 200
    poses, deadline = [], time.time() + 20
    while therapist.device()["state"] != "ready":
        assert time.time() < deadline, therapist.device()
        d = therapist.device()
        assert d["faults"] == [], d["faults"]
        poses.append((time.time(), d["measured_pose_deg"][0]))
        time.sleep(0.1)
    assert abs(therapist.device()["measured_pose_deg"][0]) < 0.5
    # Slow on the way back: the move to neutral's 10 °/s (a sample's 0.1 s is ≥ 1°).
    for (t0, q0), (t1, q1) in zip(poses, poses[1:]):
        assert abs(q1 - q0) / (t1 - t0) <= 12.0, poses


def test_the_whole_daemon_stopped_mid_stroke_is_no_runaway(pushing_server):
    """ankled stopped as a whole (SIGSTOP, as a virtual machine's host stops its guest) for
    80-100 ms, four times, while guided with help as needed moves the foot with the patient
    pushing: the supervisor's model held the drives' target through each gap (a real drive
    does) while the simulated drives, stopped with the loop, had held nothing, and correct
    sessions stopped as a runaway (CI and the fresh clone's run). Now the simulated drives hold
    through a gap after which their master's SYNC comes alone (docs/can.md)."""
    therapist = pushing_server.login("therapist")
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20.0, "dorsiflexion": 15.0})
    r = create(therapist, p, mode="assist_as_needed", side="left", plan=dict(PLAN, cycles=3))
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    deadline = time.time() + 60
    while therapist.get(f"/sessions/{sid}").json()["active_results"] == [] and \
            abs(therapist.device()["measured_pose_deg"][0]) < 2.0:
        assert time.time() < deadline, "the foot never moved"
        therapist.keepalive()
        time.sleep(0.05)
    for k in range(4):
        therapist.keepalive()
        os.kill(pushing_server.proc.pid, signal.SIGSTOP)
        time.sleep(0.08 + 0.006 * k)
        os.kill(pushing_server.proc.pid, signal.SIGCONT)
        for _ in range(8):
            therapist.keepalive()
            time.sleep(0.1)
        s = therapist.get(f"/sessions/{sid}").json()
        assert s["state"] == "running", (k, s["end_reason"], s["events"])
    final = therapist.wait_session(sid, {"completed", "stopped", "aborted"}, timeout=60)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["events"] == [], final["events"]
