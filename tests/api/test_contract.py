"""The REST and WebSocket contract (docs/api.md, ctest api.contract). conftest's hooks check every
response of every test against docs/openapi.json and docs/ws-schema.json (contract.py); this
suite checks the documents themselves, shows that the checker fails what it must, and drives
every documented operation and WebSocket method against a real ankled, so that each is met
at least once (the last test counts them)."""
import json
import os
import sqlite3
import time

import jsonschema
import pytest
import requests

import contract
from conftest import SHORT_PLAN, call, connect, new_patient

OPS = [(method, path, op) for path, item in contract.OPENAPI["paths"].items()
       for method, op in item.items() if method in contract.HTTP_METHODS]


# --- The documents.

def test_every_operation_is_described_for_a_client_generator():
    ids = [op["operationId"] for _, _, op in OPS]
    assert len(ids) == len(set(ids)) and len(ids) == len(OPS)
    tags = {t["name"] for t in contract.OPENAPI["tags"]}
    for method, path, op in OPS:
        where = f"{method.upper()} {path}"
        assert op["summary"] and set(op["tags"]) <= tags, where
        assert "security" in op, where
        for requirement in op["security"]:
            for scopes in requirement.values():
                assert set(scopes) <= {"observer", "therapist", "admin"}, where
        statuses = set(op["responses"])
        assert any(s.startswith("4") for s in statuses), where
        assert statuses & {"200", "201", "101"}, where
        if op["security"] and {} not in op["security"]:
            assert "401" in statuses, where
        if "requestBody" in op:
            assert {"400", "413"} <= statuses, where
        for status, response in op["responses"].items():
            response = contract._resolve(response)
            assert response["description"], (where, status)
            if status[0] in "45":
                schema = response["content"]["application/json"]["schema"]
                assert schema.get("$ref") == "#/components/schemas/Error" or \
                    schema["allOf"][0] == {"$ref": "#/components/schemas/Error"}, (where, status)
            for media in response.get("content", {}).values():
                if "example" in media and "schema" in media:
                    errors = list(contract.validator(media["schema"], f"example {where} {status}")
                                  .iter_errors(media["example"]))
                    assert not errors, (where, status, errors[0].message)


def test_the_documents_are_valid_json_schema():
    jsonschema.Draft202012Validator.check_schema(contract.WS_SCHEMA)
    for name, schema in contract.OPENAPI["components"]["schemas"].items():
        jsonschema.Draft202012Validator.check_schema(schema)
    assert contract.OPENAPI["openapi"] == "3.1.0"


def test_the_server_serves_the_document_of_this_build(server):
    r = requests.get(server.base + "/openapi.json", timeout=10)
    assert r.status_code == 200 and r.json() == contract.OPENAPI


# --- The checker fails what it must (so that a passing suite means something).

def problems_of(method, path, status, body, ctype="application/json"):
    raw = body if isinstance(body, bytes) else json.dumps(body).encode()
    return contract.check_http(method, "http://127.0.0.1:1/api/v1" + path, status,
                               {"Content-Type": ctype}, raw)


def test_the_checker_refuses_undocumented_statuses_members_and_media_types():
    assert problems_of("GET", "/health", 200, {"status": "ok", "version": "1"}) == []
    extra = problems_of("GET", "/health", 200, {"status": "ok", "version": "1", "uptime_s": 3})
    assert extra and "uptime_s" in extra[0]
    assert "not documented" in problems_of("GET", "/device", 418, {"error": {"code": "x", "message": ""}})[0]
    assert "media type" in problems_of("GET", "/health", 200, b"<html></html>", "text/html")[0]
    assert problems_of("GET", "/nothing/here", 200, {})
    assert problems_of("GET", "/nothing/here", 404, {"error": {"code": "not_found", "message": "no"}}) == []
    # A code the route does not give for that status, and an error without its message.
    assert problems_of("POST", "/device/reset", 409, {"error": {"code": "forbidden", "message": "m"}})
    assert problems_of("POST", "/device/reset", 409, {"error": {"code": "wrong_state"}})
    assert problems_of("POST", "/device/reset", 409, {"error": {"code": "wrong_state", "message": "m"}}) == []
    # A documented route that the server does not have.
    gone = problems_of("GET", "/sessions/1", 404, {"error": {"code": "not_found", "message": "no such endpoint"}})
    assert gone and "no such endpoint" in gone[0]
    # A long column is checked whole: a null or a string deep inside it is found.
    column = [0.1 * i for i in range(2000)]
    preview = {"plan": {**SHORT_PLAN, "amplitude_neg_deg": 5.0, "hold_s": 0.0, "warmup_cycles": 0,
                        "warmup_start_fraction": 0.5},
               "duration_s": 3.0, "rate_hz": 100.0,
               "samples": {"t_s": column, "angle_deg": column, "omega_deg_s": column, "accel_deg_s2": column,
                           "jerk_deg_s3": column, "displacement_mm": [column] * 3,
                           "ankle_center_mm": [column] * 3},
               "metrics": {"duration_s": 1.0, "constant_speed_fraction": 0.5, "peak_accel_deg_s2": 1.0,
                           "peak_jerk_deg_s3": 1.0, "fluctuations": 0, "sparc": [-1.0], "ldlj": [-2.0],
                           "ankle_misalignment_mm": 0.1},
               "violations": [], "warnings": []}
    assert problems_of("POST", "/plans/preview", 200, preview) == []
    for bad in (None, "x", True):
        broken = json.loads(json.dumps(preview))
        broken["samples"]["jerk_deg_s3"][1500] = bad
        assert problems_of("POST", "/plans/preview", 200, broken), bad
    # A method the path does not list may only be refused.
    assert problems_of("DELETE", "/patients/3", 405, {"error": {"code": "method_not_allowed", "message": "m"}}) == []
    assert problems_of("DELETE", "/patients/3", 200, {"ok": True})


def test_the_checker_refuses_bad_websocket_messages():
    pending = {"1": "ping", "2": "subscribe"}
    assert contract.check_ws(json.dumps({"jsonrpc": "2.0", "id": 1, "result": "pong"}), pending) == []
    assert contract.check_ws(json.dumps({"jsonrpc": "2.0", "id": 1, "result": "ping!"}), pending)
    assert contract.check_ws(json.dumps({"jsonrpc": "2.0", "id": 2, "result": {"topics": []}}), pending)
    assert contract.check_ws(json.dumps({"jsonrpc": "2.0", "id": 9, "result": "pong"}), pending)
    assert contract.check_ws("not json", pending)
    note = {"jsonrpc": "2.0", "method": "safety", "params": {
        "t_s": 1.0, "kind": "estop", "value": 0, "limit": 0, "unit": "", "action": "quick_stop", "leg": None,
        "session_id": 3, "seq": 4}}
    assert contract.check_ws(json.dumps(note), pending) == []
    del note["params"]["seq"]
    assert contract.check_ws(json.dumps(note), pending)
    note["params"].update(seq=4, colour="red")
    assert contract.check_ws(json.dumps(note), pending)


def test_a_violation_fails_the_request_that_met_it(server, monkeypatch):
    doc = json.loads(json.dumps(contract.OPENAPI))
    health = doc["paths"]["/health"]["get"]["responses"]["200"]["content"]["application/json"]
    health["schema"] = {"type": "object", "required": ["uptime_s"]}
    monkeypatch.setattr(contract, "OPENAPI", doc)
    monkeypatch.setattr(contract, "_validators", {})
    with pytest.raises(contract.ContractError, match="uptime_s"):
        requests.get(server.base + "/health", timeout=10)
    del contract.violations[:]  # seen and expected: not this test's failure


# --- Every operation, its success and its characteristic errors, against a real server.

def test_auth_and_system_routes(server):
    assert requests.get(server.base + "/health", timeout=10).status_code == 200
    r = requests.post(server.base + "/auth/login", json={"username": "admin"}, timeout=10)
    assert r.status_code == 422 and r.json()["error"]["field"] == "password"
    r = requests.post(server.base + "/auth/login", data="{", timeout=10)
    assert r.status_code == 400 and r.json()["error"]["code"] == "bad_json"
    admin = server.login("admin")
    assert admin.get("/metrics").status_code == 200
    r = admin.post("/auth/ws-ticket")
    assert r.status_code == 200 and r.json()["expires_in_s"] > 0
    other = server.login("observer")
    assert other.post("/auth/logout").status_code == 200
    assert other.get("/device").status_code == 401
    r = requests.get(server.base + "/ws", timeout=10)
    assert r.status_code == 426 and r.json()["error"]["code"] == "upgrade_required"
    r = requests.get(server.base + "/ws?ticket=nope", headers={"Connection": "Upgrade", "Upgrade": "websocket",
                                                               "Sec-WebSocket-Version": "13",
                                                               "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="},
                     timeout=10)
    assert r.status_code == 401


def test_login_back_off_is_documented(fresh_server):
    codes = [requests.post(fresh_server.base + "/auth/login", json={"username": "admin", "password": "wrong"},
                           timeout=20).status_code for _ in range(7)]
    assert set(codes) == {401, 429}


def test_device_limits_and_the_sessions_clinical_record(server, therapist, observer):
    limits = observer.get("/device/limits")
    assert limits.status_code == 200 and limits.json()["max_session_s"] > 0
    patient = new_patient(therapist)
    sid = therapist.post("/sessions", {"patient_id": patient["id"], "plan": SHORT_PLAN}).json()["id"]
    r = therapist.patch(f"/sessions/{sid}", {"notes": "calm", "pain_before": 3})
    assert r.status_code == 200 and r.json()["notes"] == "calm" and r.json()["pain_before"] == 3
    assert therapist.patch(f"/sessions/{sid}", {"pain_after": 11}).status_code == 422
    assert observer.patch(f"/sessions/{sid}", {"notes": "x"}).status_code == 403
    # Assessments: none yet for this patient; a therapy session's result cannot be applied.
    assert observer.get(f"/patients/{patient['id']}/assessments").json() == []
    r = therapist.post(f"/sessions/{sid}/apply-limits", {"margin_deg": 2})
    assert r.status_code == 409 and r.json()["error"]["code"] == "not_an_assessment"
    # A short one (range ends of 2°, reached before any resistance) and its result applied.
    r = therapist.post("/sessions", {"patient_id": patient["id"], "assessment": {
        "speed_deg_s": 3, "max_positive_deg": 2, "max_negative_deg": 2}})
    assert r.status_code == 201, r.text
    aid = r.json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{aid}/start").status_code == 200
    done = therapist.wait_session(aid, {"completed", "stopped", "aborted"}, timeout=30)
    assert [d["stop"] for d in done["assessment_result"]["directions"]] == ["range_end"] * 2
    assert [s["id"] for s in observer.get(f"/patients/{patient['id']}/assessments").json()] == [aid]
    r = therapist.post(f"/sessions/{aid}/apply-limits", {"margin_deg": 0.5})
    assert r.status_code == 200, r.text
    assert r.json()["applied"]["rom_limits_deg"]["dorsiflexion"] == 1.5


def test_users_and_the_audit_log(server, admin, therapist):
    name = f"u{int(time.time() * 1000) % 10**9}"
    r = admin.post("/users", {"username": name, "role": "observer", "password": "long enough"})
    assert r.status_code == 201 and r.json()["username"] == name
    assert admin.post("/users", {"username": name, "role": "observer", "password": "long enough"}).status_code == 409
    assert admin.post("/users", {"username": name + "x", "role": "boss", "password": "long enough"}).status_code == 422
    assert therapist.post("/users", {"username": "t", "role": "observer", "password": "long enough"}).status_code == 403
    listed = admin.get("/users")
    assert listed.status_code == 200 and name in [u["username"] for u in listed.json()]
    assert therapist.get("/users").status_code == 403
    r = admin.patch(f"/users/{name}", {"disabled": True})
    assert r.status_code == 200 and r.json()["disabled"] is True
    r = requests.post(server.base + "/auth/login", json={"username": name, "password": "long enough"}, timeout=20)
    assert r.status_code == 403 and r.json()["error"]["code"] == "account_disabled"
    assert admin.patch(f"/users/{name}", {"password": "a new long one"}).json()["disabled"] is True
    assert admin.patch("/users/admin", {"disabled": True}).json()["error"]["code"] == "own_account"
    entries = admin.get("/audit", params={"limit": 5})
    assert entries.status_code == 200 and 1 <= len(entries.json()) <= 5
    older = admin.get("/audit", params={"before": entries.json()[0]["id"], "limit": 1})
    assert older.status_code == 200 and older.json()[0]["id"] < entries.json()[0]["id"]
    assert admin.get("/audit", params={"limit": 0}).status_code == 422
    assert admin.get("/audit", params={"before": "x"}).status_code == 404
    csv = admin.get("/audit.csv")
    assert csv.status_code == 200 and csv.text.startswith("id,at_unix_s,")
    assert therapist.get("/audit.csv").status_code == 403


def test_patients_plans_and_preview(server, therapist, observer):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20})
    assert therapist.post("/patients", {"pseudonym": p["pseudonym"]}).status_code == 409
    assert therapist.post("/patients", {"pseudonym": "P/bad"}).status_code == 422
    assert therapist.post("/patients", {"pseudonym": 7}).status_code == 400
    assert observer.get("/patients").status_code == 200
    assert observer.get(f"/patients/{p['id']}").status_code == 200
    assert observer.get("/patients/999999").status_code == 404
    r = therapist.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"dorsiflexion": 10}})
    assert r.status_code == 200 and r.json()["rom_limits_deg"]["dorsiflexion"] == 10
    # A raise needs its confirmation; the history has every change and goes back.
    assert therapist.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"dorsiflexion": 12}}).status_code == 409
    assert therapist.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"dorsiflexion": 12}, "confirm_raise": True}).status_code == 200
    history = observer.get(f"/patients/{p['id']}/limit-history")
    assert history.status_code == 200 and [e["source"] for e in history.json()] == ["edited", "edited", "created"]
    first = history.json()[-1]["id"]
    assert observer.post(f"/patients/{p['id']}/limit-history/{first}/restore", {}).status_code == 403
    assert therapist.post(f"/patients/{p['id']}/limit-history/999999/restore", {}).status_code == 404
    r = therapist.post(f"/patients/{p['id']}/limit-history/{first}/restore", {"confirm_raise": True})
    assert r.status_code == 200 and r.json()["rom_limits_deg"]["dorsiflexion"] == p["rom_limits_deg"]["dorsiflexion"]
    assert therapist.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"sideways": 1}}).status_code == 422
    # A raise from the clinic (tests/clinic/test_patients.py brings a real one from another
    # robot): none held is 404; one held (as the clinic's import leaves it) is shown, an observer
    # may not confirm it, the therapist does.
    assert observer.get(f"/patients/{p['id']}/clinic-raise").status_code == 404
    assert therapist.post(f"/patients/{p['id']}/clinic-raise/confirm").status_code == 404
    held = dict(observer.get(f"/patients/{p['id']}").json()["rom_limits_deg"], dorsiflexion=14)
    db = sqlite3.connect(os.path.join(server.data_dir, "ankled.db"), timeout=10)
    with db:
        db.execute("INSERT INTO clinic_pending_raises(patient_id, doc, raised, limits_hlc, received_at) "
                   "VALUES(?,?,?,?,?)", (p["id"], json.dumps({"rom_limits_deg": held, "force_limit_n": 150}),
                                         '["dorsiflexion"]', json.dumps({"physical_ms": 1, "counter": 0,
                                                                          "instance": "x"}), time.time()))
    db.close()
    r = observer.get(f"/patients/{p['id']}/clinic-raise")
    assert r.status_code == 200 and r.json()["raised"] == ["dorsiflexion"], r.text
    assert observer.post(f"/patients/{p['id']}/clinic-raise/confirm").status_code == 403
    r = therapist.post(f"/patients/{p['id']}/clinic-raise/confirm")
    assert r.status_code == 200 and r.json()["rom_limits_deg"]["dorsiflexion"] == 14, r.text
    # A possible duplicate from the clinic (tests/clinic/test_same_person.py brings a real one):
    # none is 409; one flagged (as the clinic's import leaves it) is shown, an observer may not
    # confirm it, the therapist does.
    assert observer.get(f"/patients/{p['id']}").json()["clinic"] == {
        "from_robot": None, "clamped": [], "raise_held": False, "possible_duplicates": [],
        "same_person_confirmed": None, "pseudonym_taken": None}
    other = {"origin_instance": "0b0e5b6c-0000-4000-8000-000000000007", "local_id": 7}
    confirm = f"/patients/{p['id']}/clinic-duplicate/confirm"
    assert therapist.post(confirm, {"other": other}).status_code == 409
    db = sqlite3.connect(os.path.join(server.data_dir, "ankled.db"), timeout=10)
    with db:
        db.execute("UPDATE patients SET clinic_state = json_set(coalesce(clinic_state, '{}'), "
                   "'$.possible_duplicates', json(?), '$.pseudonym_taken', ?) WHERE id = ?",
                   (json.dumps([dict(other, robot="ward-z")]), "P-TAKEN", p["id"]))
    db.close()
    # A rename by the clinic to a pseudonym another patient here has (the store's import leaves
    # it so: tests/store/store_clinic_import_test.cpp): the clinic's name, beside the one kept.
    assert observer.get(f"/patients/{p['id']}").json()["clinic"]["pseudonym_taken"] == "P-TAKEN"
    assert next(q for q in observer.get("/patients").json() if q["id"] == p["id"])["clinic"][
        "possible_duplicates"] == [
        {"clinic_id": other, "robot": "ward-z"}]
    assert observer.post(confirm, {"other": other}).status_code == 403
    assert therapist.post(confirm, {"other": 7}).status_code == 400
    r = therapist.post(confirm, {"other": other})
    assert r.status_code == 200 and r.json()["clinic"]["same_person_confirmed"] == {
        "clinic_id": other, "robot": "ward-z"}, r.text
    # Sessions on the clinic's other robots (tests/clinic/test_history.py brings real ones): none
    # without a records service.
    r = observer.get(f"/patients/{p['id']}/clinic-sessions")
    assert r.status_code == 200 and r.json() == [], r.text
    assert observer.get("/patients/999999/clinic-sessions").status_code == 404
    assert observer.patch(f"/patients/{p['id']}", {"display_name": "x"}).status_code == 403
    # The FHIR export (its Bundle's own contract is HL7's schema: tests/api/test_records.py).
    r = therapist.get(f"/patients/{p['id']}/fhir")
    assert r.status_code == 200 and r.json()["resourceType"] == "Bundle"
    assert observer.get(f"/patients/{p['id']}/fhir").status_code == 403
    # Normal ranges and goals (tests/api/test_records.py checks them in depth).
    assert observer.get("/normal-ranges").status_code == 200
    assert observer.get("/clinic").json()["device_id"]
    admin = server.login("admin")
    r = admin.s.put(server.base + "/normal-ranges", json={"ranges_deg": {"eversion": 15},
                                                          "source": "World J Orthop 2017;8(1):21-29, Table 5"}, timeout=10)
    assert r.status_code == 200, r.text
    r = admin.s.put(server.base + "/clinic", json={"name": "Ankle clinic"}, timeout=10)
    assert r.status_code == 200 and r.json()["name"] == "Ankle clinic", r.text
    goal = therapist.post(f"/patients/{p['id']}/goals", {"direction": "eversion", "target_deg": 10,
                                                          "due_date": "2027-01-31"})
    assert goal.status_code == 201, goal.text
    assert observer.get(f"/patients/{p['id']}/goals").status_code == 200
    r = therapist.s.delete(server.base + f"/patients/{p['id']}/goals/{goal.json()['id']}", timeout=10)
    assert r.status_code == 200, r.text
    r = therapist.post(f"/patients/{p['id']}/plans", {"plan": SHORT_PLAN})
    assert r.status_code == 201
    assert observer.get(f"/patients/{p['id']}/plans").json()[0]["id"] == r.json()["id"]
    assert therapist.post(f"/patients/{p['id']}/plans", dict(SHORT_PLAN, cycles=1000, ramp_s=600)).status_code == 422
    r = observer.post("/plans/preview", {"plan": SHORT_PLAN, "patient_id": p["id"]})
    assert r.status_code == 200 and len(r.json()["samples"]["t_s"]) <= 2000
    assert observer.post("/plans/preview", {"plan": SHORT_PLAN, "patient_id": 999999}).status_code == 404
    deep = "[" * 200 + "]" * 200
    r = therapist.s.post(server.base + "/plans/preview", data=deep, timeout=10)
    assert r.status_code == 400 and r.json()["error"]["code"] == "too_deep"
    r = therapist.s.post(server.base + "/plans/preview", data=b'{"a":"' + b"x" * 1_100_000 + b'"}', timeout=10)
    assert r.status_code == 413


def test_a_session_end_to_end_with_the_websocket(server, therapist, observer):
    therapist.make_ready()
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 3})
    r = therapist.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN})
    assert r.status_code == 422 and r.json()["error"]["code"] == "plan_out_of_limits"
    assert r.json()["error"]["violations"]
    p = new_patient(therapist)
    r = therapist.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=3)})
    assert r.status_code == 201 and r.json()["state"] == "created" and r.json()["repetitions"] == []
    sid = r.json()["id"]
    assert therapist.post("/sessions/999999/start").status_code == 404
    assert therapist.post(f"/sessions/{sid}/pause").status_code == 409

    ws = connect(server, therapist)
    try:
        assert call(ws, "ping")["result"] == "pong"
        assert call(ws, "subscribe", {"topics": ["telemetry", "session", "safety"], "rate_hz": 20}, 2)["result"]
        assert call(ws, "take_control", id_=3)["result"] == {"controlling": True}
        r = therapist.post(f"/sessions/{sid}/start")
        assert r.status_code == 200 and r.json()["started_by"] == "therapist"
        assert therapist.post(f"/sessions/{sid}/start").status_code == 409
        r = therapist.patch(f"/patients/{p['id']}", {"force_limit_n": 50})
        assert r.status_code == 409 and r.json()["error"]["code"] == "session_active"
        assert therapist.keepalive().status_code == 200
        assert observer.keepalive().status_code == 403
        therapist.wait_session(sid, ("running",))
        assert call(ws, "keepalive", id_=4)["result"]["controlling"] is True
        assert therapist.post(f"/sessions/{sid}/pause").status_code == 200
        therapist.wait_session(sid, ("paused",))
        assert therapist.post(f"/sessions/{sid}/resume").status_code == 200
        assert therapist.post(f"/sessions/{sid}/stop").status_code == 200
        done = therapist.wait_session(sid, ("stopped", "completed"))
        assert done["started_at"] < done["ended_at"]
        # Every message so far went through the checker; read what is left until the summary.
        deadline = time.time() + 20
        events = set()
        while "summary" not in events and time.time() < deadline:
            msg = json.loads(ws.recv())
            if msg.get("method") == "session":
                events.add(msg["params"]["event"])
        assert {"state", "summary"} <= events
        assert call(ws, "release_control", id_=5)["result"] == {"controlling": False}
        assert call(ws, "nope", id_=6)["error"]["code"] == -32601
    finally:
        ws.close()
    assert observer.get(f"/sessions/{sid}").status_code == 200
    assert observer.get("/sessions", params={"patient_id": p["id"]}).json()[0]["id"] == sid
    assert observer.get("/sessions", params={"patient_id": "x"}).status_code == 404
    csv = observer.get(f"/sessions/{sid}/telemetry.csv")
    assert csv.status_code == 200 and csv.text.count("\n") > 10
    assert observer.get("/sessions/999999/telemetry.csv").status_code == 404


def test_device_routes_and_the_e_stop(server, therapist, observer):
    assert observer.get("/device").status_code == 200
    coarse = requests.get(server.base + "/device/summary", timeout=10)  # no token
    assert coarse.status_code == 200 and coarse.json()["state"] == therapist.device()["state"]
    assert observer.post("/device/reset").status_code == 403
    assert observer.post("/device/estop").status_code == 200
    deadline = time.time() + 5
    while not therapist.device()["latched"] and time.time() < deadline:
        time.sleep(0.05)
    assert "estop" in therapist.device()["faults"]
    assert therapist.post("/device/home").status_code == 409  # latched
    assert therapist.post("/device/reset").status_code == 200
    assert therapist.post("/device/disable").status_code in (200, 409)
    therapist.make_ready()
    assert therapist.post("/device/disable").status_code == 200


def test_the_plan_library_and_continuing_a_stopped_session(server, therapist, observer):
    p = new_patient(therapist)
    lib = therapist.post("/plan-library", {"name": f"contract {time.time_ns()}", "plan": SHORT_PLAN,
                                           "progression": {"step_deg": 1.0, "per": "session"}})
    assert lib.status_code == 201, lib.text
    lib_id = lib.json()["id"]
    assert observer.get("/plan-library", params={"retired": "true"}).status_code == 200
    assert observer.get(f"/plan-library/{lib_id}/today", params={"patient_id": p["id"]}).status_code == 200
    made = therapist.post("/sessions", {"patient_id": p["id"], "library_plan_id": lib_id})
    assert made.status_code == 201 and made.json()["protocol"]["steps"] == 0, made.text
    assert therapist.get(f"/sessions/{made.json()['id']}").status_code == 200
    assert therapist.patch(f"/plan-library/{lib_id}", {"retired": True}).status_code == 200
    assert therapist.post("/sessions", {"patient_id": p["id"], "library_plan_id": lib_id}).status_code == 409
    # A session stopped after its first repetition continues with the rest.
    sid = therapist.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=4)}).json()["id"]
    therapist.make_ready()
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    deadline = time.time() + 30
    while therapist.get(f"/sessions/{sid}").json()["progress"]["cycle"] < 1 and time.time() < deadline:
        therapist.keepalive()
        time.sleep(0.05)
    assert therapist.post(f"/sessions/{sid}/stop").status_code == 200
    therapist.wait_session(sid, {"stopped"})
    r = therapist.post(f"/sessions/{sid}/continue")
    assert r.status_code == 201, r.text
    assert therapist.post(f"/sessions/{sid}/continue").status_code == 409


def test_every_documented_operation_was_met():
    """Last in this file: what the tests above met, operation by operation."""
    met = {(m, path) for m, path, _ in contract.seen}
    missing = [f"{m.upper()} {path}" for m, path, _ in OPS if (m, path) not in met]
    assert not missing, missing
    successes = {(m, path) for m, path, status in contract.seen if status[0] in "23"}
    unmet = [f"{m.upper()} {path}" for m, path, _ in OPS if (m, path) not in successes and path != "/ws"]
    assert not unmet, unmet
