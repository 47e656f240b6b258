"""The passive range-of-motion assessment through the REST API on the simulated device: a session
of its own kind that finds the simulated patient's end of range in both directions within 1°,
stores the result with the torque-angle curves, lists it with the patient, and offers it as the
patient's new limits with a margin. The simulated patient's range is set in the config file
([device.sim_patient_end_deg]) so that the assessment takes seconds, not minutes."""
import shutil

import pytest

from conftest import Server, new_patient
from test_dds import Logger, _domains

ENDS = {"plantarflexion": 7.0, "dorsiflexion": 4.0}


@pytest.fixture(scope="module")
def stiff(tmp_path_factory):
    d = tmp_path_factory.mktemp("assess")
    cfg = d / "ankled.toml"
    domain = next(_domains)
    cfg.write_text(f'[device]\nid = "assess-{domain}"\n[dds]\ndomain_id = {domain}\n'
                   "[device.sim_patient_end_deg]\n"
                   + "".join(f"{k} = {v}\n" for k, v in ENDS.items()))
    s = Server(data_dir=str(d), extra=["--config", str(cfg)])
    s.add_users()
    s.start()
    s.domain = domain
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)


def run_assessment(client, patient, **spec):
    body = {"patient_id": patient["id"],
            "assessment": {"motion": "plantarflexion_dorsiflexion", "speed_deg_s": 3.0,
                           "torque_threshold_nm": 10.0, **spec}}
    r = client.post("/sessions", body)
    assert r.status_code == 201, r.text
    session = r.json()
    assert session["kind"] == "assessment"
    assert session["assessment"]["torque_threshold_nm"] == 10.0
    assert "plan" not in session
    client.make_ready()
    r = client.post(f"/sessions/{session['id']}/start")
    assert r.status_code == 200, r.text
    return client.wait_session(session["id"], {"completed", "stopped", "aborted"}, timeout=60)


def test_an_assessment_finds_each_direction_within_a_degree_and_stores_it(stiff, tmp_path):
    t = stiff.login("therapist")
    p = new_patient(t, rom_limits_deg={"plantarflexion": 3.0, "dorsiflexion": 2.0})
    log = Logger(stiff.domain, tmp_path / "dds.jsonl", "--topics", "ankle_rehab_Assessment")
    done = run_assessment(t, p)
    assert done["state"] == "completed", (done["end_reason"], done["events"])
    assert done["end_reason"] == "completed"
    result = done["assessment_result"]
    assert result["outcome"] == "completed"
    found = {d["direction"]: d for d in result["directions"]}
    assert set(found) == set(ENDS)
    for direction, end in ENDS.items():
        d = found[direction]
        assert d["stop"] == "torque_threshold", d
        assert abs(d["reached_deg"] - end) <= 1.0, (direction, d)
        assert 10.0 <= d["resistance_nm"] < 12.0
        # Beyond the patient's stored limits: the assessment looks for the patient's own range.
        assert d["reached_deg"] > p["rom_limits_deg"][direction]
        curve = result["curves"][direction]
        assert len(curve) > 20
        angles = [a for a, _ in curve]
        assert angles == sorted(angles), "one point per step outwards"
        assert curve[-1][1] > curve[0][1] + 5, "the resistance rises towards the end"
        assert abs(angles[-1] - d["reached_deg"]) < 0.5
    # Hospital systems get the same result on DDS (the curves stay in the REST API).
    log.wait_for(lambda l: any(a["session_id"] == done["id"]
                               for a in l.samples("ankle_rehab_Assessment")), "the assessment")
    log.stop()
    [published] = [a for a in log.samples("ankle_rehab_Assessment") if a["session_id"] == done["id"]]
    assert published["device_id"] == f"assess-{stiff.domain}"
    assert published["patient_pseudonym"] == p["pseudonym"]
    assert published["outcome"] == "completed"
    assert published["started_by"] == "therapist"
    assert published["torque_threshold_nm"] == 10.0
    assert [(d["direction"], d["reached_deg"], d["stop"]) for d in published["directions"]] == \
        [(d["direction"], d["reached_deg"], d["stop"]) for d in result["directions"]]
    listed = t.get(f"/patients/{p['id']}/assessments").json()
    assert [s["id"] for s in listed] == [done["id"]]
    assert listed[0]["assessment_result"]["directions"] == result["directions"]
    # The result less a 1.5° margin becomes the patient's limits in its two directions; where
    # that raises a limit, only once the therapist confirmed it (issue 28).
    raises = [d for d in ENDS if round(found[d]["reached_deg"] - 1.5, 1) > p["rom_limits_deg"][d]]
    assert raises, "this patient's range lies beyond its limits: the result raises them"
    r = t.post(f"/sessions/{done['id']}/apply-limits", {"margin_deg": 1.5})
    assert r.status_code == 409 and r.json()["error"]["code"] == "raise_unconfirmed", r.text
    assert all(d in r.json()["error"]["message"] for d in raises), r.text
    r = t.post(f"/sessions/{done['id']}/apply-limits", {"margin_deg": 1.5, "confirm_raise": True})
    assert r.status_code == 200, r.text
    rom = r.json()["patient"]["rom_limits_deg"]
    for direction in ENDS:
        assert rom[direction] == pytest.approx(round(found[direction]["reached_deg"] - 1.5, 1))
    assert rom["inversion"] == p["rom_limits_deg"]["inversion"], "other directions untouched"


def test_assessment_input_is_checked_in_words_with_the_devices_range(stiff):
    t = stiff.login("therapist")
    p = new_patient(t)
    cases = [({"speed_deg_s": 5.0}, "speed_deg_s", "3°/s"),
             ({"torque_threshold_nm": 40}, "torque_threshold_nm", "between 1 and 15 N·m"),
             ({"max_negative_deg": 40}, "max_negative_deg", "dorsiflexion"),
             ({"directions": "sideways"}, "directions", "both, positive or negative"),
             ({"speed_deg_s": "fast"}, "speed_deg_s", "must be a number")]
    for spec, field, words in cases:
        r = t.post("/sessions", {"patient_id": p["id"], "assessment": spec})
        assert r.status_code in (400, 422), r.text
        e = r.json()["error"]
        assert e["field"] == field, e
        assert words in e["message"], e
    # An observer may not start one; a plan session's result cannot be applied.
    assert stiff.login("observer").post("/sessions", {"patient_id": p["id"], "assessment": {}}).status_code == 403
    r = t.post("/sessions", {"patient_id": p["id"], "plan": {"profile": "blended", "amplitude_deg": 2,
                                                             "omega_max_deg_s": 5, "ramp_s": 0.2}})
    assert r.status_code == 201, r.text
    r = t.post(f"/sessions/{r.json()['id']}/apply-limits", {})
    assert r.status_code == 409 and r.json()["error"]["code"] == "not_an_assessment"


def test_a_stopped_assessment_keeps_what_it_found(stiff):
    t = stiff.login("therapist")
    p = new_patient(t)
    r = t.post("/sessions", {"patient_id": p["id"], "assessment": {"speed_deg_s": 3.0}})
    sid = r.json()["id"]
    t.make_ready()
    assert t.post(f"/sessions/{sid}/start").status_code == 200
    import time
    deadline = time.time() + 30
    while time.time() < deadline:  # until the first direction has its result
        t.keepalive()
        d = t.device()
        if d["session"] and d["session"]["assessment_directions"]:
            break
        time.sleep(0.05)
    assert d["session"]["kind"] == "assessment"
    assert d["session"]["assessment_directions"][0]["direction"] == "plantarflexion"
    assert t.post(f"/sessions/{sid}/stop").status_code == 200
    done = t.wait_session(sid, {"stopped"}, timeout=30)
    assert done["assessment_result"]["outcome"] == "stopped"
    assert [d["direction"] for d in done["assessment_result"]["directions"]] == ["plantarflexion"]
