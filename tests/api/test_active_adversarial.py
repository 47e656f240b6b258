"""Issue 27's adversarial pass of the active programs through REST on the daemon's simulated
device, through CAN (one ankled for the module, a relaxed patient): every setting exactly at its
bound is accepted and just beyond it refused naming the field, the bound a refusal states is
itself accepted, and the programs at their bounds run without a safety stop; a Stop in an
isometric rest keeps the contractions done; the e-stop and the dead-man's release mid-motion in
each of the five modes (docs/training-modes.md, docs/safety.md)."""
import re
import time

import requests

import pytest

from conftest import new_patient
from test_active import PLAN, create, run
from test_active_pushing import server_with

LIMITS = {"plantarflexion": 20.0, "dorsiflexion": 15.0}  # less the 0.5° margin: 19.5°, 14.5°
FAST_PLAN = dict(PLAN, amplitude_deg=14.0, omega_max_deg_s=15.0, ramp_s=0.6)

# (mode, other settings, field, exactly at its bound, just beyond it)
BOUNDS = [
    ("isometric", {}, "angle_deg", 19.5, 19.51),
    ("isometric", {}, "angle_deg", -14.5, -14.51),
    ("isometric", {}, "contractions_per_direction", 10, 11),
    ("isometric", {}, "contractions_per_direction", 1, 0),
    ("isometric", {}, "contraction_s", 15.0, 15.01),
    ("isometric", {}, "contraction_s", 1.0, 0.99),
    ("isometric", {}, "rest_s", 120.0, 120.01),
    ("isometric", {}, "rest_s", 1.0, 0.99),
    ("isometric", {}, "torque_limit_nm", 150.0, 150.01),
    ("isometric", {}, "torque_limit_nm", 5.0, 4.99),
    ("isometric", {}, "spasm_rate_nm_s", 1000.0, 1000.1),
    ("isometric", {}, "torque_cutoff_hz", 200.0, 200.1),
    ("isokinetic", {"positive_deg": 19.5, "negative_deg": 14.5}, "speed_deg_s", 25.0, 25.01),
    ("isokinetic", {}, "speed_deg_s", 2.0, 1.99),
    ("isokinetic", {}, "positive_deg", 19.5, 19.51),
    ("isokinetic", {}, "negative_deg", 14.5, 14.51),
    ("isokinetic", {}, "repetitions", 20, 21),
    ("isokinetic", {}, "rest_s", 60.0, 60.01),
    ("isokinetic", {}, "rest_s", 0.0, -0.01),
    ("isotonic", {}, "resist_nm", 60.0, 60.01),
    ("isotonic", {}, "resist_nm", 0.0, -0.01),
    ("isotonic", {}, "repetitions", 50, 51),
    ("isotonic", {}, "duration_s", 600.0, 600.1),
    ("isotonic", {}, "duration_s", 5.0, 4.99),
    ("isotonic", {"damping_nm_s_rad": 100.0}, "inertia_kg_m2", 20.0, 20.01),
    ("isotonic", {}, "damping_nm_s_rad", 100.0, 100.1),
    ("assist_as_needed", {"plan": PLAN}, "max_stiffness_nm_rad", 500.0, 500.1),
    ("assist_as_needed", {"plan": PLAN, "max_stiffness_nm_rad": 50}, "min_stiffness_nm_rad",
     50.0, 50.01),
    ("assist_as_needed", {"plan": PLAN}, "adapt_per_s", 10.0, 10.01),
    ("assist_as_needed", {"plan": PLAN}, "behind_deg", 0.1, 0.099),
    ("active_rom", {}, "attempt_s", 30.0, 30.01),
    ("active_rom", {}, "attempt_s", 2.0, 1.99),
]


def test_each_setting_at_its_bound_is_accepted_and_just_beyond_refused_naming_it(
        server, therapist):
    p = new_patient(therapist, rom_limits_deg=LIMITS)
    for mode, other, field, at, beyond in BOUNDS:
        r = create(therapist, p, mode=mode, **other, **{field: at})
        assert r.status_code == 201, (mode, field, at, r.text)
        assert r.json()["active"][field] == at
        r = create(therapist, p, mode=mode, **other, **{field: beyond})
        assert r.status_code == 422, (mode, field, beyond, r.text)
        assert r.json()["error"]["field"] == field, (mode, field, r.text)
        assert r.json()["error"]["message"].startswith(("must lie between", "the ")), r.text
    # The stability bounds depend on the loop rate and the filter: the bound a refusal states
    # (3 significant digits) is accepted. Stated rounded to the nearest, 0.222 kg·m² and
    # 3.8 N·m·s/rad were refused as below "at least 0.222" and "at least 3.8".
    inertia = stated_bound(therapist, p, "inertia_kg_m2", inertia_kg_m2=0.01)
    damping = stated_bound(therapist, p, "damping_nm_s_rad", inertia_kg_m2=inertia,
                           damping_nm_s_rad=0.1)
    for mode, extra in [("isotonic", {}), ("active_rom", {}), ("assist_as_needed", {"plan": PLAN})]:
        r = create(therapist, p, mode=mode, inertia_kg_m2=inertia, damping_nm_s_rad=damping,
                   **extra)
        assert r.status_code == 201, (mode, r.text)


def stated_bound(client, patient, field, **settings):
    r = create(client, patient, mode="isotonic", **settings)
    assert r.status_code == 422 and r.json()["error"]["field"] == field, r.text
    return float(re.search(r"at least ([0-9.]+)", r.json()["error"]["message"]).group(1))


def test_programs_at_their_bounds_run_without_a_safety_stop(server, therapist):
    """The fastest isokinetic stroke over the patient's whole range, the lightest admittance
    (M and B at their stated bounds, no resistance, K at its most) and the angle held at the
    patient's limit less the margin: each runs to its end with no safety event."""
    p = new_patient(therapist, rom_limits_deg=LIMITS)
    inertia = stated_bound(therapist, p, "inertia_kg_m2", inertia_kg_m2=0.01)
    damping = stated_bound(therapist, p, "damping_nm_s_rad", inertia_kg_m2=inertia,
                           damping_nm_s_rad=0.1)
    light = {"inertia_kg_m2": inertia, "damping_nm_s_rad": damping}
    for settings in [
            dict(mode="isometric", angle_deg=19.5, contractions_per_direction=1, contraction_s=1.0,
                 rest_s=1.0, directions="positive"),
            dict(mode="isokinetic", speed_deg_s=25.0, positive_deg=19.5, negative_deg=14.5,
                 repetitions=1, rest_s=0.0),
            dict(mode="isotonic", resist_nm=0.0, duration_s=5.0, positive_deg=19.5,
                 negative_deg=14.5, **light),
            dict(mode="assist_as_needed", plan=FAST_PLAN, max_stiffness_nm_rad=500.0,
                 min_stiffness_nm_rad=0.0, **light)]:
        final, _ = run(server, therapist, p, **settings)
        assert final["state"] == "completed", (settings, final["end_reason"], final["events"])
        assert final["events"] == [], (settings["mode"], final["events"])
        if settings["mode"] == "isokinetic":
            for r in final["active_results"]:
                assert abs(r["mean_speed_deg_s"] - 25.0) <= 0.05 * 25.0, r


def test_a_stop_in_an_isometric_rest_keeps_the_contractions_done(server, therapist):
    """Stop pressed in the rest after the first contraction: the session ends `stopped` (by the
    therapist) with that contraction's result and its curve, in GET and the session's summary."""
    p = new_patient(therapist)
    r = create(therapist, p, mode="isometric", angle_deg=5.0, contractions_per_direction=2,
               contraction_s=1.0, rest_s=10.0)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    wait_for(therapist, sid, lambda s, d: len(s["active_results"]) == 1, 30)
    time.sleep(1.0)  # well inside the 10 s rest
    assert therapist.post(f"/sessions/{sid}/stop").status_code == 200
    final = therapist.wait_session(sid, {"completed", "stopped", "aborted"}, timeout=30)
    assert (final["state"], final["end_reason"], final["stopped_by"]) == (
        "stopped", "stop", "therapist"), final
    [done] = final["active_results"]
    assert done["sign"] == 1 and done["index"] == 0 and 18 <= len(done["curve"]) <= 21
    assert final["active_summary"]["positive"]["count"] == 1
    assert final["active_summary"]["negative"]["count"] == 0
    assert therapist.device()["state"] == "stopped"


def wait_for(client, sid, ready, timeout_s):
    """Feeds the dead-man until ready(session, device); both then."""
    deadline = time.time() + timeout_s
    while True:
        client.keepalive()
        s, d = client.get(f"/sessions/{sid}").json(), client.device()
        if ready(s, d):
            return s, d
        assert s["state"] == "running", (s["state"], s["end_reason"], s["events"])
        assert time.time() < deadline, s
        time.sleep(0.05)


# A patient who pushes all the time once relaxed for the zero (3 s): an 8 N·m sinusoid, enough
# to move the foot in every admittance mode.
PUSHING = ("[device.sim_patient]\nrest_s = 3.0\n[device.sim_patient.plantarflexion_dorsiflexion]\n"
           "kind = \"sinusoid\"\ntorque_nm = 8.0\nfrequency_hz = 0.25\n")


@pytest.fixture(scope="module")
def pushing_server():
    yield from server_with(PUSHING)


def started(server, mode, settings):
    """A therapist's client and the id of a new patient's `mode` session, started."""
    therapist = server.login("therapist")
    r = create(therapist, new_patient(therapist), mode=mode, **settings)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    return therapist, sid


def angle(d):
    return d["measured_pose_deg"][0]


# Per mode: its settings, and when it is mid-motion (after a first result where the mode has
# several, so that the results so far are not none).
MID_MOTION = {
    "isometric": (dict(angle_deg=5.0, contractions_per_direction=2, contraction_s=2.0, rest_s=1.0,
                       directions="positive"),
                  lambda s, d: len(s["active_results"]) == 1),
    "isokinetic": (dict(speed_deg_s=10.0, positive_deg=8.0, negative_deg=8.0, repetitions=2,
                        rest_s=0.5),
                   lambda s, d: len(s["active_results"]) == 1 and abs(angle(d)) < 3.0),
    "isotonic": (dict(resist_nm=3.0, duration_s=20.0), lambda s, d: abs(angle(d)) > 2.0),
    "assist_as_needed": (dict(plan=dict(PLAN, cycles=2)),
                         lambda s, d: len(s["active_results"]) == 1 and 2.0 < abs(angle(d)) < 6.0),
    "active_rom": (dict(attempt_s=6.0), lambda s, d: abs(angle(d)) > 2.0),
}


@pytest.mark.parametrize("mode", list(MID_MOTION))
def test_an_estop_mid_motion_disables_the_drives_and_keeps_the_results_so_far(
        pushing_server, mode):
    settings, mid_motion = MID_MOTION[mode]
    therapist, sid = started(pushing_server, mode, settings)
    before, at = wait_for(therapist, sid, mid_motion, 60)
    seen = time.time()  # the loop's time at[t_s] is at most this old
    assert requests.post(pushing_server.base + "/device/estop", timeout=5).status_code == 200
    took = time.time() - seen
    d = therapist.wait_device("aborted", timeout=2)
    assert "estop" in d["faults"] and d["latched"], d["faults"]
    final = therapist.wait_session(sid, {"aborted"}, timeout=10)
    [stop] = [e for e in final["events"] if e["kind"] == "estop"]
    # Stopped within the request's time from the last sample read mid-motion (GET /device's body
    # is reused for up to 20 ms, and built from the hub's latest sample, up to 20 ms more) and
    # the two cycles it takes (docs/safety.md: in the next cycle; bench/ measures the latency).
    assert stop["t_s"] <= at["t_s"] + 0.04 + took + 0.004, (stop, took)
    assert [(r["sign"], r["index"]) for r in final["active_results"]] == [
        (r["sign"], r["index"]) for r in before["active_results"]], "the results so far, no more"
    time.sleep(0.3)  # the quick stop's ramp
    held = therapist.device()
    assert all(x["state"] != "operation_enabled" for x in held["drives"]), held["drives"]
    # No motion after it, nor after the reset, until a new start.
    assert therapist.post("/device/reset").status_code == 200
    time.sleep(1.0)
    after = therapist.device()
    assert after["state"] == "idle" and abs(angle(after) - angle(held)) < 0.2, (held, after)
    assert therapist.post(f"/sessions/{sid}/start").status_code == 409
def first_stroke_under_way():
    """A new watch of the first isokinetic stroke: under way once the foot has reached the
    range's negative end (-8°) and come back within 3° of neutral, with no result yet."""
    seen_end = []

    def under_way(s, d):
        if angle(d) < -7.5:
            seen_end.append(True)
        return bool(seen_end) and not s["active_results"] and abs(angle(d)) < 3.0

    return under_way


# Per mode: its settings, a new watch of when it is mid-stroke, and what its results must be
# once resumed.
MID_STROKE = {
    "isokinetic": (dict(speed_deg_s=10.0, positive_deg=8.0, negative_deg=8.0, repetitions=1,
                        rest_s=0.5),
                   first_stroke_under_way),
    "isotonic": (dict(resist_nm=3.0, duration_s=8.0), lambda: lambda s, d: abs(angle(d)) > 2.0),
    "assist_as_needed": (dict(plan=dict(PLAN, cycles=2)),
                         lambda: lambda s, d: not s["active_results"] and 2.0 < abs(angle(d)) < 6.0),
}


@pytest.mark.parametrize("mode", list(MID_STROKE))
def test_a_pause_mid_stroke_holds_the_foot_and_resumes_without_a_jump(pushing_server, mode):
    settings, watch = MID_STROKE[mode]
    therapist, sid = started(pushing_server, mode, settings)
    wait_for(therapist, sid, watch(), 60)
    assert therapist.post(f"/sessions/{sid}/pause").status_code == 200
    time.sleep(1.6)  # the pause ramp (1.26 s at most), then held while the patient pushes on
    poses = []
    for _ in range(10):
        therapist.keepalive()
        poses.append(angle(therapist.device()))
        time.sleep(0.1)
    held = therapist.get(f"/sessions/{sid}").json()
    assert held["state"] == "paused", (held["end_reason"], held["events"])
    assert max(poses) - min(poses) < 0.3, poses
    assert therapist.post(f"/sessions/{sid}/resume").status_code == 200
    final = therapist.wait_session(sid, {"completed", "stopped", "aborted"}, timeout=60)
    assert final["state"] == "completed", (final["end_reason"], final["events"])
    assert final["events"] == [], final["events"]
    results = final["active_results"]
    if mode == "isokinetic":
        assert [r["sign"] for r in results] == [1, -1]
        for r in results:  # the paused stroke's held part is not counted as its speed
            assert abs(r["mean_speed_deg_s"] - 10.0) <= 0.05 * 10.0, r
    elif mode == "assist_as_needed":
        assert [r["index"] for r in results] == [0, 1]
        assert all(0.0 <= r["patient_share"] <= 1.0 for r in results), results
    else:
        assert results and all(r["furthest_deg"] <= 15.5 for r in results), results
