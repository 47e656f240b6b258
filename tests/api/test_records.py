"""What a clinic's records need (issue 28) through the REST API on the simulated device: the side
of a patient's affected ankle and of each session (checked in words, defaulting to the
patient's, corrected by PATCH), and the FHIR R4 export of a patient (GET /patients/{id}/fhir):
every Bundle the tests export (a patient with a therapy, an assessment and an active session;
a patient with none) is validated against HL7's own FHIR JSON schema (fhir.schema.json of npm
@medplum/definitions, pinned by package-lock.json) with python3-jsonschema, and its content
checked: the pseudonym and no name, a Procedure per session, an Observation per direction with
UCUM units on the session's side, the Device with the configured id."""
import json
import os
import shutil

import jsonschema
import pytest

from conftest import SHORT_PLAN, Server, new_patient
from test_dds import _domains

ROOT = os.path.join(os.path.dirname(__file__), "../..")
SCHEMA = os.path.join(ROOT, "node_modules/@medplum/definitions/dist/fhir/r4/fhir.schema.json")
SNOMED = "http://snomed.info/sct"
UCUM = "http://unitsofmeasure.org"
OWN = "urn:ankle-rehab:fhir:CodeSystem:ankle-measures"


@pytest.fixture(scope="module")
def fhir_schema():
    with open(SCHEMA, encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft6Validator.check_schema(schema)
    return jsonschema.Draft6Validator(schema)


@pytest.fixture(scope="module")
def stiff(tmp_path_factory):
    """A simulated patient whose range ends at 7° plantarflexion and 4° dorsiflexion: an
    assessment takes seconds."""
    d = tmp_path_factory.mktemp("records")
    cfg = d / "ankled.toml"
    domain = next(_domains)
    cfg.write_text(f'[device]\nid = "records-{domain}"\n[dds]\ndomain_id = {domain}\n'
                   "[device.sim_patient_end_deg]\nplantarflexion = 7.0\ndorsiflexion = 4.0\n")
    s = Server(data_dir=str(d), extra=["--config", str(cfg)])
    s.add_users()
    s.start()
    s.device_id = f"records-{domain}"
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)


def run(client, body):
    r = client.post("/sessions", body)
    assert r.status_code == 201, r.text
    session = r.json()
    client.make_ready()
    r = client.post(f"/sessions/{session['id']}/start")
    assert r.status_code == 200, r.text
    return client.wait_session(session["id"], {"completed", "stopped", "aborted"}, timeout=120)


def test_sides_are_checked_in_words_default_to_the_patients_and_can_be_corrected(stiff):
    t = stiff.login("therapist")
    r = t.post("/patients", {"pseudonym": f"SIDE-{os.getpid()}", "affected_side": "both"})
    assert r.status_code == 422, r.text
    assert r.json()["error"] == {"code": "out_of_range", "field": "affected_side",
                                 "message": "affected_side must be left, right or unknown"}
    assert new_patient(t)["affected_side"] == "unknown"  # none said: not recorded
    p = new_patient(t, affected_side="left")
    assert p["affected_side"] == "left"
    assert t.get(f"/patients/{p['id']}").json()["affected_side"] == "left"
    # A session trains the patient's affected ankle unless it names the other.
    s = t.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}).json()
    assert s["side"] == "left"
    other = t.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN, "side": "right"}).json()
    assert other["side"] == "right"
    assert {x["id"]: x["side"] for x in t.get(f"/sessions?patient_id={p['id']}").json()} == \
        {s["id"]: "left", other["id"]: "right"}
    r = t.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN, "side": 3})
    assert r.status_code == 400 and r.json()["error"]["field"] == "side", r.text
    r = t.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN, "side": "middle"})
    assert r.status_code == 422 and r.json()["error"]["message"] == "side must be left, right or unknown"
    # An active program's own side and the session's must agree; the session's side is its program's.
    r = t.post("/sessions", {"patient_id": p["id"], "side": "left",
                             "active": {"mode": "isometric", "side": "right"}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "side", r.text
    a = t.post("/sessions", {"patient_id": p["id"], "side": "right", "active": {"mode": "isometric"}}).json()
    assert a["side"] == "right" and a["active"]["side"] == "right"
    # The patient's side changes with PATCH; a session's side is corrected by PATCH too.
    r = t.patch(f"/patients/{p['id']}", {"affected_side": "right"})
    assert r.status_code == 200 and r.json()["affected_side"] == "right", r.text
    r = t.patch(f"/sessions/{s['id']}", {"side": "right"})
    assert r.status_code == 200 and r.json()["side"] == "right", r.text
    r = t.patch(f"/sessions/{s['id']}", {"side": "up"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "side", r.text
    assert t.get(f"/sessions/{s['id']}").json()["side"] == "right"


def put(client, path, body):
    return client.s.put(client.server.base + path, json=body, timeout=20)


def delete(client, path):
    return client.s.delete(client.server.base + path, timeout=20)


def export(client, patient_id):
    r = client.get(f"/patients/{patient_id}/fhir")
    assert r.status_code == 200, r.text
    assert r.headers["Content-Type"].startswith("application/fhir+json")
    assert "attachment" in r.headers["Content-Disposition"]
    return r.json()


def errors(validator, bundle):
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message[:200]}"
            for e in validator.iter_errors(bundle)]


def resources(bundle, kind):
    return [e["resource"] for e in bundle["entry"] if e["resource"]["resourceType"] == kind]


def test_the_schema_refuses_what_fhir_refuses(fhir_schema):
    """The validator is the real one: an unknown field, a missing required element, a Reference
    with a member it has not and a dateTime without a zone are errors (so a Bundle that passes
    has none of them). HL7's JSON schema checks structure and formats, not code value sets."""
    good = {"resourceType": "Patient", "active": True}
    assert not errors(fhir_schema, good)
    assert errors(fhir_schema, {**good, "pseudonym": "P-1"})
    assert errors(fhir_schema, {"resourceType": "Procedure", "status": "completed"})  # no subject
    assert errors(fhir_schema, {"resourceType": "Procedure", "status": "completed", "subject": {"ref": "Patient/1"}})
    assert errors(fhir_schema, {"resourceType": "Observation", "status": "final", "code": {"text": "x"},
                                "effectiveDateTime": "2026-12-24T10:00:00"})


def test_the_fhir_export_of_every_kind_of_session_is_valid_fhir_r4(stiff, fhir_schema):
    t = stiff.login("therapist")
    p = new_patient(t, affected_side="left", display_name="Ann Example",
                    rom_limits_deg={"plantarflexion": 15.0, "dorsiflexion": 10.0})
    empty = export(t, p["id"])
    assert not errors(fhir_schema, empty), errors(fhir_schema, empty)
    therapy = run(t, {"patient_id": p["id"], "plan": SHORT_PLAN, "notes": "tolerated well",
                      "pain_before": 3})
    assessment = run(t, {"patient_id": p["id"], "side": "right",
                         "assessment": {"speed_deg_s": 3.0, "torque_threshold_nm": 10.0}})
    active = run(t, {"patient_id": p["id"], "active": {"mode": "isometric", "angle_deg": 2.0,
                                                       "contractions_per_direction": 1,
                                                       "contraction_s": 1.0, "rest_s": 1.0}})
    for s in (therapy, assessment, active):
        assert s["state"] == "completed", s
    bundle = export(t, p["id"])
    found = errors(fhir_schema, bundle)
    assert not found, "\n".join(found[:20])
    assert bundle["resourceType"] == "Bundle" and bundle["type"] == "collection"
    # Every reference resolves inside the Bundle.
    urls = {e["fullUrl"] for e in bundle["entry"]}
    text = json.dumps(bundle)
    refs = []

    def walk(x):
        if isinstance(x, dict):
            if "reference" in x:
                refs.append(x["reference"])
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
    walk(bundle)
    assert refs and set(refs) <= urls, set(refs) - urls
    # The patient by pseudonym only: no name, not even the tablet's display name.
    [patient] = resources(bundle, "Patient")
    assert patient["identifier"][0]["value"] == p["pseudonym"]
    assert "name" not in patient and "Ann Example" not in text
    [device] = resources(bundle, "Device")
    assert device["identifier"][0]["value"] == stiff.device_id
    procedures = resources(bundle, "Procedure")
    assert [x["identifier"][0]["value"] for x in procedures] == [str(s["id"]) for s in (therapy, assessment, active)]
    assert all(x["status"] == "completed" for x in procedures)
    sides = [x["bodySite"][0]["text"] for x in procedures]
    assert sides == ["Left ankle joint", "Right ankle joint", "Left ankle joint"], sides
    assert procedures[0]["note"][0]["text"] == "tolerated well"
    observations = resources(bundle, "Observation")
    by_code = {c["code"]: o for o in observations for c in o["code"]["coding"] if c["system"] == OWN}
    # Therapy: the best angle reached each way; assessment: the passive range found and the
    # resistance there; active: the peak torque each way.
    for code in ("plantarflexion-reached-rom", "dorsiflexion-reached-rom",
                 "plantarflexion-passive-rom", "dorsiflexion-passive-rom"):
        o = by_code[code]
        q = o["valueQuantity"]
        assert q["system"] == UCUM and q["code"] == "deg", q
        assert {"system": SNOMED, "code": "364564000", "display": "Range of joint movement"} in o["code"]["coding"]
    best = max(r["rom_positive_deg"] for r in therapy["repetitions"])
    assert by_code["plantarflexion-reached-rom"]["valueQuantity"]["value"] == round(best, 2)
    found_pf = next(d for d in assessment["assessment_result"]["directions"] if d["direction"] == "plantarflexion")
    pf = by_code["plantarflexion-passive-rom"]
    assert pf["valueQuantity"]["value"] == round(found_pf["reached_deg"], 2)
    assert pf["component"][0]["valueQuantity"]["code"] == "N.m"
    assert pf["bodySite"]["coding"][0] == {"system": SNOMED, "code": "70258002:272741003=24028007",
                                           "display": "Right ankle joint"}
    torque = [o for code, o in by_code.items() if code.endswith("-isometric-peak-torque")]
    assert len(torque) == 2 and all(o["valueQuantity"]["code"] == "N.m" for o in torque), by_code.keys()
    # Exports are stable: the same records keep their uuids.
    again = export(t, p["id"])
    assert [e["fullUrl"] for e in again["entry"]] == [e["fullUrl"] for e in bundle["entry"]]


def test_the_fhir_export_needs_a_therapist_and_an_existing_patient(stiff):
    t = stiff.login("therapist")
    o = stiff.login("observer")
    p = new_patient(t)
    assert o.get(f"/patients/{p['id']}/fhir").status_code == 403
    r = t.get("/patients/999999/fhir")
    assert r.status_code == 404 and r.json()["error"]["code"] == "not_found", r.text


def test_normal_ranges_are_cited_editable_by_an_admin_and_say_when_they_lie_beyond_the_device(stiff):
    t = stiff.login("therapist")
    a = stiff.login("admin")
    ranges = {r["direction"]: r for r in t.get("/normal-ranges").json()}
    assert list(ranges) == ["plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"]
    assert {k: ranges[k]["deg"] for k in ranges} == {"plantarflexion": 50, "dorsiflexion": 20, "inversion": 35,
                                                     "eversion": 15, "adduction": None, "abduction": None}
    assert ranges["plantarflexion"]["source"].startswith("World J Orthop 2017")
    # The device reaches 27.5° plantarflexion: a normal 50° lies beyond it, and says so.
    assert ranges["plantarflexion"]["beyond_device"] and ranges["plantarflexion"]["device_deg"] < 50
    assert not ranges["eversion"]["beyond_device"]
    body = {"ranges_deg": {"adduction": 25, "dorsiflexion": None}, "source": "Clinic protocol 2026"}
    assert put(t, "/normal-ranges", body).status_code == 403
    r = put(a, "/normal-ranges", {"ranges_deg": {"adduction": 25}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "source", r.text
    r = put(a, "/normal-ranges", {"ranges_deg": {"sideways": 3}, "source": "x"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "ranges_deg.sideways", r.text
    r = put(a, "/normal-ranges", {"ranges_deg": {"adduction": 120}, "source": "x"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "ranges_deg.adduction", r.text
    r = put(a, "/normal-ranges", body)
    assert r.status_code == 200, r.text
    after = {x["direction"]: x for x in r.json()}
    assert after["adduction"]["deg"] == 25 and after["adduction"]["source"] == "Clinic protocol 2026"
    assert after["adduction"]["updated_by"] == "admin"
    assert after["dorsiflexion"]["deg"] is None
    assert after["plantarflexion"]["deg"] == 50  # not named: unchanged
    put(a, "/normal-ranges", {"ranges_deg": {"adduction": None, "dorsiflexion": 20},
                                     "source": "World J Orthop 2017;8(1):21-29, Table 5"})


def test_goals_are_checked_kept_per_patient_and_say_when_they_lie_beyond_the_device(stiff):
    t = stiff.login("therapist")
    o = stiff.login("observer")
    p = new_patient(t, affected_side="right")
    r = t.post(f"/patients/{p['id']}/goals", {"direction": "dorsiflexion", "target_deg": 15, "due_date": "2027-02-01"})
    assert r.status_code == 201, r.text
    g = r.json()
    assert g["side"] == "right" and g["target_deg"] == 15 and g["target_torque_nm"] is None and not g["beyond_device"]
    far = t.post(f"/patients/{p['id']}/goals", {"direction": "plantarflexion", "target_deg": 45, "due_date": "2027-03-01",
                                               "side": "left", "note": "normal range"}).json()
    assert far["beyond_device"] and far["device_deg"] < 45 and far["side"] == "left"
    torque = t.post(f"/patients/{p['id']}/goals", {"direction": "plantarflexion", "target_torque_nm": 20,
                                                  "due_date": "2027-03-01"})
    assert torque.status_code == 201 and torque.json()["target_torque_nm"] == 20
    for bad, field in (({"direction": "up", "target_deg": 5, "due_date": "2027-01-01"}, "direction"),
                       ({"direction": "eversion", "due_date": "2027-01-01"}, "target_deg"),
                       ({"direction": "eversion", "target_deg": 5, "due_date": "2027-02-30"}, "due_date"),
                       ({"direction": "eversion", "target_deg": 500, "due_date": "2027-01-01"}, "target_deg")):
        r = t.post(f"/patients/{p['id']}/goals", bad)
        assert r.status_code == 422 and r.json()["error"]["field"] == field, (bad, r.text)
    assert o.post(f"/patients/{p['id']}/goals", {"direction": "eversion", "target_deg": 5,
                                                 "due_date": "2027-01-01"}).status_code == 403
    listed = o.get(f"/patients/{p['id']}/goals").json()
    assert [x["id"] for x in listed] == [g["id"], far["id"], torque.json()["id"]]
    assert delete(t, f"/patients/{p['id']}/goals/{far['id']}").json() == {"ok": True}
    assert delete(t, f"/patients/{p['id']}/goals/{far['id']}").status_code == 404
    other = new_patient(t)
    assert delete(t, f"/patients/{other['id']}/goals/{g['id']}").status_code == 404
    assert [x["id"] for x in t.get(f"/patients/{p['id']}/goals").json()] == [g["id"], torque.json()["id"]]
    assert t.get("/patients/999999/goals").status_code == 404


def test_a_goal_that_would_make_the_clinic_record_too_long_is_refused_in_words(stiff):
    """Each goal travels in the patient's clinic record, one DDS sample of at most 60 000 bytes
    (docs/dds.md, "No sample in fragments"). The goal that would make it longer is a 422 in words
    and is not kept; the patient's limits can still be lowered (the change leaves as before)."""
    t = stiff.login("therapist")
    p = new_patient(t)
    goal = {"direction": "dorsiflexion", "target_deg": 15, "due_date": "2027-02-01",
            "note": "\u0001" * 500}  # the note's bound; 3000 bytes once escaped in JSON
    for added in range(100):
        r = t.post(f"/patients/{p['id']}/goals", goal)
        if r.status_code != 201:
            break
    assert r.status_code == 422, r.text
    err = r.json()["error"]
    assert err["code"] == "too_long" and "60000" in err["message"], err
    assert "remove goals or shorten their notes" in err["message"], err
    assert 10 < added < 100 and len(t.get(f"/patients/{p['id']}/goals").json()) == added
    r = t.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"plantarflexion": 20}})
    assert r.status_code == 200, r.text


def test_the_clinic_is_named_by_an_admin_and_the_device_id_is_the_configured_one(stiff):
    t = stiff.login("therapist")
    a = stiff.login("admin")
    c = t.get("/clinic").json()
    assert c["device_id"] == stiff.device_id and c["name"] == "" and c["software_version"]
    assert put(t, "/clinic", {"name": "Ankle clinic"}).status_code == 403
    r = put(a, "/clinic", {"name": "Line one\nline two"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "name", r.text
    r = put(a, "/clinic", {"name": "Ankle clinic Nord"})
    assert r.status_code == 200 and r.json()["name"] == "Ankle clinic Nord", r.text
    assert t.get("/clinic").json()["name"] == "Ankle clinic Nord"
