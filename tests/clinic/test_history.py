"""A patient's history from every robot, on every robot (docs/clinic.md, "History from every
robot"): the records service sends each clinic patient with their session summaries and
assessments from all robots (ClinicPatient's `history`); a robot keeps the other robots' ones
read-only beside its own. On robot b, a patient first seen on robot a shows a's sessions
(GET /patients/{id}/clinic-sessions) and a's assessment, with its torque-angle curves, among the
patient's assessments (GET /patients/{id}/assessments, the list the server's active modes take
the last passive torque curve from), each labelled by robot a; a itself lists only its own.
And the clinic view's FHIR export of the patient (GET /records/v1/clinic/patients/{p}/fhir),
built from PostgreSQL across robots by the robot's own builder: valid FHIR R4, both robots'
sessions with the resources and identifiers each robot's own export gives them, no name. A
session's side, notes (at the robot's bound, hostile) and pain travel too: in PostgreSQL, in b's
lists of a's sessions and assessments, and in the clinic's export."""
import json
import os

import jsonschema
import requests

from conftest import Records, robot, wait_until
from test_view import PASSWORD, add_user

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
# HL7's FHIR JSON schema (npm @medplum/definitions, pinned by package-lock.json), as the robot's
# export test (tests/api/test_records.py) validates with.
SCHEMA = os.path.join(ROOT, "node_modules/@medplum/definitions/dist/fhir/r4/fhir.schema.json")

# The simulated patient's end of range, so that the assessment takes seconds
# (docs/assessment.md), beyond the plan's 5°.
ENDS = {"plantarflexion": 8.0, "dorsiflexion": 7.0}
SIM = "[device.sim_patient_end_deg]\n" + "".join(f"{k} = {v}\n" for k, v in ENDS.items())


# A therapist's notes at the robot's bound (4000 bytes of UTF-8), as hostile as text gets:
# quotes, a backslash, SQL, newlines, a tab, non-ASCII of one to four bytes.
HOSTILE = ('He said "it\'s fine" \\ then\n\'); DROP TABLE sessions;--\r\n\tSchmerz ü, 痛み, '
           '🦶 {"notes": null}\n')
HOSTILE += "é" * ((4000 - len(HOSTILE.encode())) // 2)
HOSTILE += "x" * (4000 - len(HOSTILE.encode()))
assert len(HOSTILE.encode()) == 4000


def details(session):
    """A session's side, notes and pain, as the robot's REST and the other robots name them."""
    return {"side": session["side"], "notes": session["notes"],
            "pain_before": session["pain_before"], "pain_after": session["pain_after"]}


def details_in_postgres(db, device_id, session_id):
    got = db.rows("SELECT json_build_object('side', s.side, 'notes', s.notes, 'pain_before', "
                  "s.pain_before, 'pain_after', s.pain_after)::text FROM sessions s JOIN devices d "
                  f"ON d.id = s.device WHERE d.device_id = '{device_id}' AND "
                  f"s.session_id = {session_id}")
    return json.loads(got[0][0]) if got else None


def by_pseudonym(r, pseudonym):
    found = [p for p in r.therapist.get("/patients").json() if p["pseudonym"] == pseudonym]
    return found[0] if found else None


def run_assessment(r, patient):
    t = r.therapist
    s = t.post("/sessions", {"patient_id": patient["id"], "assessment": {
        "motion": "plantarflexion_dorsiflexion", "speed_deg_s": 3.0,
        "torque_threshold_nm": 10.0}})
    assert s.status_code == 201, s.text
    t.make_ready()
    assert t.post(f"/sessions/{s.json()['id']}/start").status_code == 200
    sid = s.json()["id"]
    done = t.wait_session(sid, {"completed", "stopped", "aborted"}, timeout=60)
    assert done["state"] == "completed", (done["end_reason"], done["events"])
    # Its end (the reason, the result) is the store's next transaction after its state's.
    wait_until(lambda: t.get(f"/sessions/{sid}").json().get("assessment_result"),
               "the assessment's result stored", timeout=10)
    return t.get(f"/sessions/{sid}").json()


def resources(bundle, kind):
    return [e for e in bundle["entry"] if e["resource"]["resourceType"] == kind]


def test_on_robot_b_a_patient_of_robot_a_shows_as_sessions_and_last_assessment(clinic, db):
    # The service with its view (the FHIR export at the end).
    accounts = clinic["tmp_path"] / "clinic-accounts.db"
    add_user(accounts, "head", "therapist")
    add_user(accounts, "nurse", "observer")
    clinic["records"].stop()
    clinic["records"] = Records(db, clinic["domain"], "--listen", "127.0.0.1:0", "--accounts",
                                str(accounts))
    a = robot(clinic, "ward-h", config=SIM)
    b = robot(clinic, "ward-i", config=SIM)
    r = a.therapist.post("/patients", {"pseudonym": f"P-hist-{clinic['domain']}",
                                       "display_name": "Ada Byron", "affected_side": "left",
                                       "rom_limits_deg": {"plantarflexion": 20,
                                                          "dorsiflexion": 15}})
    assert r.status_code == 201, r.text
    on_a = r.json()
    pseudonym = on_a["pseudonym"]
    a.patient = on_a
    therapy = a.run_session(2)
    # The notes and pain after the end, and the other ankle than the patient's affected one.
    too_long = a.therapist.patch(f"/sessions/{therapy['id']}", {"notes": HOSTILE + "x"})
    assert too_long.status_code == 422, too_long.text
    r = a.therapist.patch(f"/sessions/{therapy['id']}", {"notes": HOSTILE, "pain_before": 3,
                                                          "pain_after": 1, "side": "right"})
    assert r.status_code == 200, r.text
    therapy = r.json()
    assert details(therapy) == {"side": "right", "notes": HOSTILE, "pain_before": 3,
                                "pain_after": 1}
    assessed = run_assessment(a, on_a)
    r = a.therapist.patch(f"/sessions/{assessed['id']}", {"notes": "stiff at the end\n",
                                                          "pain_after": 2})
    assert r.status_code == 200, r.text
    assessed = r.json()
    assert details(assessed)["side"] == "left"
    # In the central record, intact.
    for done in (therapy, assessed):
        wait_until(lambda: details_in_postgres(db, a.device_id, done["id"]) == details(done),
                   f"session {done['id']}'s side, notes and pain in PostgreSQL")
    wait_until(lambda: by_pseudonym(b, pseudonym) is not None, "the patient on robot b")
    on_b = by_pseudonym(b, pseudonym)

    # a's sessions on b, labelled by robot a, with a's numbers.
    def a_sessions_on_b():
        got = b.therapist.get(f"/patients/{on_b['id']}/clinic-sessions")
        assert got.status_code == 200, got.text
        return got.json()
    # (An assessment has no SessionSummary: it comes with its result, below.)
    wait_until(lambda: therapy["id"] in {s["session_id"] for s in a_sessions_on_b()},
               "a's session in b's history")
    shown = {s["session_id"]: s for s in a_sessions_on_b()}
    t = shown[therapy["id"]]
    assert t["robot"] == a.device_id and t["outcome"] == "completed"
    assert t["repetitions"] == therapy["progress"]["cycle"] == 2
    assert abs(t["started_unix_s"] - therapy["started_at"]) < 0.01
    best = max(rep["rom_positive_deg"] for rep in a.session(therapy["id"])["repetitions"])
    assert abs(t["rom_positive_deg"] - best) < 0.01, (t, best)
    assert "patient_pseudonym" not in t and "device_id" not in t
    wait_until(lambda: details({s["session_id"]: s for s in a_sessions_on_b()}[therapy["id"]])
               == details(therapy), "a's session's side, notes and pain on b")
    assert [s["session_id"] for s in a_sessions_on_b()] == [therapy["id"]]

    # a's assessment is b's last assessment of the patient, with its result and curves.
    def a_assessment_on_b():
        got = b.therapist.get(f"/patients/{on_b['id']}/assessments").json()
        return [s for s in got if s.get("robot") == a.device_id and s["id"] == assessed["id"]]
    wait_until(lambda: a_assessment_on_b(), "a's assessment among b's")
    listed = b.therapist.get(f"/patients/{on_b['id']}/assessments").json()
    assert listed[0].get("robot") == a.device_id and listed[0]["id"] == assessed["id"], listed
    remote = listed[0]
    assert remote["patient_id"] == on_b["id"] and remote["kind"] == "assessment"
    mine = assessed["assessment_result"]
    theirs = remote["assessment_result"]
    assert theirs["motion"] == mine["motion"] and theirs["outcome"] == "completed"
    assert [(d["direction"], d["reached_deg"], d["stop"]) for d in theirs["directions"]] == \
        [(d["direction"], d["reached_deg"], d["stop"]) for d in mine["directions"]]
    for direction in ENDS:
        assert len(mine["curves"][direction]) > 20
        assert theirs["curves"][direction] == mine["curves"][direction], direction
    assert remote["started_at"] == assessed["started_at"]
    wait_until(lambda: details(a_assessment_on_b()[0]) == details(assessed),
               "a's assessment's side, notes and pain on b")

    # Read-only on b: not one of b's own sessions, and no name came with it.
    assert b.therapist.get(f"/sessions?patient_id={on_b['id']}").json() == []
    assert "Byron" not in json.dumps(a_sessions_on_b()) + json.dumps(listed)
    # An assessment made on b afterwards is the last one there, and a's is still listed.
    mine_b = run_assessment(b, on_b)
    listed = b.therapist.get(f"/patients/{on_b['id']}/assessments").json()
    assert [(s.get("robot"), s["id"]) for s in listed] == \
        [(None, mine_b["id"]), (a.device_id, assessed["id"])]

    # a lists its own sessions only once: none of them came back as another robot's (b ran no
    # therapy session), and b's assessment reaches a labelled by b.
    wait_until(lambda: any(s.get("robot") == b.device_id for s in a.therapist.get(
        f"/patients/{on_a['id']}/assessments").json()), "b's assessment on a")
    on_a_list = a.therapist.get(f"/patients/{on_a['id']}/assessments").json()
    assert [(s.get("robot"), s["id"]) for s in on_a_list] == \
        [(b.device_id, mine_b["id"]), (None, assessed["id"])]
    assert a.therapist.get(f"/patients/{on_a['id']}/clinic-sessions").json() == []
    assert a.therapist.get("/patients/999999/clinic-sessions").status_code == 404

    # The clinic's FHIR export from the central record: every robot's sessions.
    view = f"http://127.0.0.1:{clinic['records'].view_port}/records/v1"

    def token(user):
        r = requests.post(view + "/auth/login", json={"username": user, "password": PASSWORD},
                          timeout=30)
        assert r.status_code == 200, r.text
        return {"Authorization": "Bearer " + r.json()["token"]}
    head = token("head")
    wait_until(lambda: db.count("assessments") == 2 and db.count("sessions") == 3,
               "both robots' sessions in PostgreSQL")
    r = requests.get(f"{view}/clinic/patients/{pseudonym}/fhir", headers=head, timeout=30)
    assert r.status_code == 200, r.text
    assert r.headers["Content-Type"].startswith("application/fhir+json")
    assert "attachment" in r.headers["Content-Disposition"]
    bundle = r.json()
    with open(SCHEMA, encoding="utf-8") as f:
        schema = json.load(f)
    found = [f"{'/'.join(map(str, e.absolute_path))}: {e.message[:200]}"
             for e in jsonschema.Draft6Validator(schema).iter_errors(bundle)]
    assert not found, "\n".join(found[:20])
    assert bundle["resourceType"] == "Bundle" and bundle["type"] == "collection"
    urls = {e["fullUrl"] for e in bundle["entry"]}
    assert len(urls) == len(bundle["entry"])
    for ref in json.dumps(bundle).split('"reference": "')[1:]:
        assert ref.split('"')[0] in urls, ref[:60]
    devices = sorted(e["resource"]["identifier"][0]["value"] for e in resources(bundle, "Device"))
    assert devices == sorted([a.device_id, b.device_id])
    [patient] = resources(bundle, "Patient")
    assert patient["resource"]["identifier"][0]["value"] == pseudonym
    assert "Byron" not in json.dumps(bundle) and "name" not in patient["resource"]
    # Robot a's sessions as a's own export has them: the same resources, by the same uuids.
    own = a.therapist.get(f"/patients/{on_a['id']}/fhir").json()
    procedures = {e["fullUrl"]: e["resource"] for e in resources(bundle, "Procedure")}
    own_procedures = {e["fullUrl"]: e["resource"] for e in resources(own, "Procedure")}
    assert set(own_procedures) < set(procedures), (own_procedures.keys(), procedures.keys())
    assert len(procedures) == 3  # a's therapy and assessment, b's assessment
    for url, mine in own_procedures.items():
        theirs = procedures[url]
        for key in ("identifier", "status", "code", "performedPeriod", "performer", "bodySite",
                    "note"):
            assert theirs.get(key) == mine.get(key), (key, theirs.get(key), mine.get(key))
    assert any(n["text"] == HOSTILE for p in procedures.values() for n in p.get("note", []))
    observations = {e["fullUrl"]: e["resource"] for e in resources(bundle, "Observation")}
    for e in resources(own, "Observation"):
        theirs = observations[e["fullUrl"]]
        assert theirs["code"] == e["resource"]["code"]
        assert theirs["valueQuantity"] == e["resource"]["valueQuantity"]
    b_procedure = [p for p in procedures.values()
                   if p["identifier"][0]["system"] == f"urn:ankle-rehab:{b.device_id}:session"]
    assert [p["identifier"][0]["value"] for p in b_procedure] == [str(mine_b["id"])]
    # A therapist's export, as on the robot; no such patient 404.
    nurse = token("nurse")
    assert requests.get(f"{view}/clinic/patients/{pseudonym}/fhir", headers=nurse,
                        timeout=30).status_code == 403
    assert requests.get(f"{view}/clinic/patients/P-nobody/fhir", headers=head,
                        timeout=30).status_code == 404
