"""REST /api/v1 against a real ankled: every route, roles, bad input, sessions."""
import time

import requests

from conftest import SHORT_PLAN, new_patient


def test_health_needs_no_auth_and_reports_the_version(server):
    r = requests.get(server.base + "/health", timeout=5)
    assert r.status_code == 200
    assert r.json()["status"] == "ok" and r.json()["version"]


def test_every_openapi_path_is_served_and_every_served_path_is_documented(server, admin):
    doc = requests.get(server.base + "/openapi.json", timeout=5).json()
    assert doc["openapi"].startswith("3.")
    served = {
        "/health", "/openapi.json", "/auth/login", "/auth/logout", "/auth/ws-ticket", "/device",
        "/device/limits", "/device/estop", "/device/reset", "/device/home", "/device/disable", "/metrics", "/users",
        "/patients", "/patients/{id}", "/patients/{id}/plans", "/plans/preview", "/sessions",
        "/sessions/{id}", "/sessions/{id}/telemetry.csv", "/sessions/{id}/start",
        "/sessions/{id}/pause", "/sessions/{id}/resume", "/sessions/{id}/stop", "/ws", "/sessions/{id}/continue",
        "/device/keepalive", "/audit", "/audit.csv", "/patients/{id}/assessments",
        "/sessions/{id}/apply-limits", "/patients/{id}/limit-history",
        "/patients/{id}/limit-history/{change}/restore", "/device/summary", "/users/{name}",
        "/clinic", "/normal-ranges", "/patients/{id}/fhir", "/patients/{id}/goals",
        "/patients/{id}/goals/{goal}", "/plan-library", "/plan-library/{id}", "/plan-library/{id}/today",
        "/patients/{id}/clinic-raise", "/patients/{id}/clinic-raise/confirm",
        "/patients/{id}/clinic-duplicate/confirm",
        "/patients/{id}/clinic-sessions"}
    assert set(doc["paths"]) == served
    for path, ops in doc["paths"].items():
        if path in ("/ws", "/device/estop", "/auth/logout"):
            continue  # upgrade only; e-stop and logout have their own tests
        for method in set(ops) - {"parameters"}:
            url = server.base + path.replace("{id}", "999999").replace("{name}", "nobody")
            r = admin.s.request(method.upper(), url, json={}, timeout=10)
            # A missing resource may be 404, but never "no such endpoint".
            assert not (r.status_code == 404 and "endpoint" in r.text), (method, path, r.text)
            assert str(r.status_code) in ops[method]["responses"] or r.status_code in (400, 404, 409, 422), \
                (method, path, r.status_code, r.text)


def test_login_logout_and_tokens(server):
    r = requests.post(server.base + "/auth/login", json={"username": "therapist", "password": "nope"}, timeout=10)
    assert r.status_code == 401 and r.json()["error"]["code"] == "bad_credentials"
    c = server.login("therapist")
    assert len(c.token) == 64
    assert c.get("/device").status_code == 200
    assert c.post("/auth/logout").status_code == 200
    r = c.get("/device")
    assert r.status_code == 401 and r.json()["error"]["code"] == "unauthorized"
    assert requests.get(server.base + "/device", timeout=5).status_code == 401
    r = requests.get(server.base + "/device", headers={"Authorization": "Bearer " + "0" * 64}, timeout=5)
    assert r.status_code == 401


def test_login_is_rate_limited(fresh_server):
    for _ in range(5):
        r = requests.post(fresh_server.base + "/auth/login", json={"username": "admin", "password": "bad-guess"}, timeout=10)
        assert r.status_code == 401
    r = requests.post(fresh_server.base + "/auth/login", json={"username": "admin", "password": "bad-guess"}, timeout=10)
    assert r.status_code == 429
    # Even the right password waits: the account is being guessed.
    r = requests.post(fresh_server.base + "/auth/login", json={"username": "admin", "password": "admin-pass-1"}, timeout=10)
    assert r.status_code == 429
    # Other accounts are not locked out.
    assert fresh_server.login("therapist").token
    log = open(fresh_server.data_dir + "/ankled.log").read()
    assert "bad-guess" not in log and "admin-pass-1" not in log


def test_roles_are_enforced_on_every_route(server, observer, therapist, admin):
    p = new_patient(therapist)
    assert observer.get("/patients").status_code == 200
    assert observer.get(f"/patients/{p['id']}").status_code == 200
    assert observer.get("/sessions").status_code == 200
    for path, body in [("/patients", {"pseudonym": "OBS-1"}), ("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}),
                       ("/device/reset", None), ("/device/home", None), (f"/patients/{p['id']}/plans", SHORT_PLAN),
                       ("/users", {"username": "x", "role": "observer", "password": "12345678"})]:
        r = observer.post(path, body)
        assert r.status_code == 403, (path, r.text)
        assert r.json()["error"]["code"] == "forbidden"
    assert observer.patch(f"/patients/{p['id']}", {"display_name": "x"}).status_code == 403
    assert therapist.post("/users", {"username": "x", "role": "observer", "password": "12345678"}).status_code == 403
    r = admin.post("/users", {"username": "newbie", "role": "observer", "password": "newbie-pass"})
    assert r.status_code == 201 and r.json()["role"] == "observer"
    assert admin.post("/users", {"username": "newbie", "role": "observer", "password": "newbie-pass"}).status_code == 409
    assert admin.post("/users", {"username": "y", "role": "king", "password": "12345678"}).status_code == 422


def test_bad_input_is_refused_with_the_field_named(server, therapist):
    base = server.base
    h = {"Authorization": "Bearer " + therapist.token, "Content-Type": "application/json"}
    r = requests.post(base + "/patients", data="{not json", headers=h, timeout=5)
    assert r.status_code == 400 and r.json()["error"]["code"] == "bad_json"
    r = requests.post(base + "/plans/preview", data='{"profile":"blended","amplitude_deg":NaN}', headers=h, timeout=5)
    assert r.status_code == 400
    r = requests.post(base + "/plans/preview", data='{"profile":"blended","amplitude_deg":1e400,"omega_max_deg_s":5,"ramp_s":1}', headers=h, timeout=5)
    assert r.status_code in (400, 422)
    if r.status_code == 422:
        assert r.json()["error"]["field"] == "amplitude_deg"
    r = therapist.post("/plans/preview", dict(SHORT_PLAN, amplitude_deg="ten"))
    assert r.status_code == 400 and r.json()["error"]["field"] == "amplitude_deg"
    r = therapist.post("/plans/preview", dict(SHORT_PLAN, amplitude_deg=-3))
    assert r.status_code == 422 and r.json()["error"]["field"] == "amplitude_deg"
    r = therapist.post("/plans/preview", dict(SHORT_PLAN, cycles=2.5))
    assert r.status_code == 400 and r.json()["error"]["field"] == "cycles"
    r = therapist.post("/plans/preview", dict(SHORT_PLAN, profile="wobbly"))
    assert r.status_code == 422 and r.json()["error"]["field"] == "profile"
    r = therapist.post("/plans/preview", dict(SHORT_PLAN, ramp_s=10))  # ramps longer than the excursion
    assert r.status_code == 422 and r.json()["error"]["field"]
    r = therapist.post("/patients", {"display_name": "no pseudonym"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "pseudonym"
    r = therapist.post("/patients", {"pseudonym": "a b/c"})
    assert r.status_code == 422
    r = therapist.post("/patients", {"pseudonym": "WIDE-1", "rom_limits_deg": {"plantarflexion": 40}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "rom_limits_deg.plantarflexion"
    r = therapist.post("/patients", {"pseudonym": "WIDE-2", "rom_limits_deg": {"sideways": 10}})
    assert r.status_code == 422
    r = therapist.post("/patients", {"pseudonym": "WIDE-3", "force_limit_n": 500})
    assert r.status_code == 422 and r.json()["error"]["field"] == "force_limit_n"
    r = therapist.post("/patients", {"pseudonym": ["list"]})
    assert r.status_code == 400
    r = requests.post(base + "/patients", data="x" * (2 << 20), headers=h, timeout=10)
    assert r.status_code == 413
    r = requests.get(base + "/device", headers={"Authorization": "Bearer " + therapist.token, "X-Big": "y" * 20000}, timeout=5)
    assert r.status_code == 431
    assert therapist.get("/patients/abc").status_code == 404
    assert therapist.get("/nope").status_code == 404
    assert therapist.s.delete(base + "/patients").status_code == 405


def test_static_files_cannot_escape_web(server):
    root = f"http://127.0.0.1:{server.port}"
    assert requests.get(root + "/", timeout=5).status_code in (200, 404)
    for path in ["/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd",
                 "/css/../../../../etc/passwd", "/%00", "/....//etc/passwd"]:
        r = requests.get(root + path, timeout=5)
        assert r.status_code in (400, 404), (path, r.status_code)
        assert "root:" not in r.text


def test_patients_and_saved_plans(server, therapist, observer):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 20}, force_limit_n=200)
    assert p["rom_limits_deg"]["plantarflexion"] == 20
    assert p["rom_limits_deg"]["dorsiflexion"] == 28  # the device's, where not lowered
    assert p["force_limit_n"] == 200
    r = therapist.patch(f"/patients/{p['id']}", {"display_name": "Renamed", "rom_limits_deg": {"dorsiflexion": 15}})
    assert r.status_code == 200
    got = observer.get(f"/patients/{p['id']}").json()
    assert got["display_name"] == "Renamed" and got["rom_limits_deg"]["dorsiflexion"] == 15
    assert got["rom_limits_deg"]["plantarflexion"] == 20
    assert any(x["id"] == p["id"] for x in observer.get("/patients").json())
    assert therapist.post("/patients", {"pseudonym": p["pseudonym"]}).status_code == 409
    assert therapist.get("/patients/999999").status_code == 404
    r = therapist.post(f"/patients/{p['id']}/plans", {"plan": SHORT_PLAN})
    assert r.status_code == 201
    plans = observer.get(f"/patients/{p['id']}/plans").json()
    assert plans[0]["plan"]["amplitude_deg"] == 5.0
    assert therapist.post("/patients/999999/plans", {"plan": SHORT_PLAN}).status_code == 404


def test_preview_moves_nothing_and_reports_violations(server, therapist):
    before = therapist.device()
    r = therapist.post("/plans/preview", {"profile": "blended", "amplitude_deg": 25.8, "omega_max_deg_s": 5.16, "ramp_s": 2})
    assert r.status_code == 200
    body = r.json()
    assert body["violations"] == []
    assert abs(body["metrics"]["constant_speed_fraction"] - 0.5106) < 0.002
    assert len(body["samples"]["t_s"]) >= 100 and len(body["samples"]["displacement_mm"]) == 3
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 10})
    r = therapist.post("/plans/preview", {"plan": dict(SHORT_PLAN, amplitude_deg=15), "patient_id": p["id"]})
    assert r.status_code == 200
    assert r.json()["violations"][0]["limit"] == "plantarflexion"
    assert therapist.device()["state"] == before["state"]


def test_a_session_runs_through_rest_with_pause_resume_and_its_record(server, therapist, observer):
    therapist.make_ready()
    p = new_patient(therapist)
    r = therapist.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=2)})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert therapist.post(f"/sessions/{sid}/pause").status_code == 409  # not running yet
    r = therapist.post(f"/sessions/{sid}/start")
    assert r.status_code == 200, r.text
    # Read your own write: GET /device (answered from memory on the I/O thread when current)
    # shows the session at once, never the body from before the start.
    d = therapist.device()
    assert d["session_id"] == sid and d["session"]["id"] == sid, d
    assert therapist.post(f"/sessions/{sid}/start").status_code == 409
    time.sleep(0.8)
    r = therapist.post(f"/sessions/{sid}/pause")
    assert r.status_code == 200 and r.json()["state"] == "paused"
    # The pause ramp is T_1 or, for a plan near the acceleration limit like this one, longer
    # (SessionEngine::pause_ramp_for): it must come to rest and hold well within 4 s.
    deadline, held = time.time() + 4.0, False
    while time.time() < deadline and not held:
        d1 = therapist.device()
        time.sleep(0.3)
        d2 = therapist.device()
        held = abs(d1["measured_pose_deg"][0] - d2["measured_pose_deg"][0]) < 0.05
    assert held, "not held while paused"
    assert therapist.post(f"/sessions/{sid}/resume").status_code == 200
    s = therapist.wait_session(sid, {"completed"}, timeout=30)
    assert s["progress"]["cycle"] == 2 and s["progress"]["cycles"] == 2
    assert [x["index"] for x in s["repetitions"]] == [0, 1]
    assert all(abs(x["rom_positive_deg"] - 5.0) < 0.3 for x in s["repetitions"])
    assert observer.get(f"/sessions?patient_id={p['id']}").json()[0]["id"] == sid
    csv = observer.get(f"/sessions/{sid}/telemetry.csv")
    assert csv.status_code == 200 and csv.headers["Content-Type"].startswith("text/csv")
    lines = csv.text.strip().split("\n")
    assert lines[0].startswith("t_s,planned_angle_deg,measured_angle_deg,measured_omega_deg_s")
    assert len(lines) > 50 * 6
    assert max(abs(float(l.split(",")[2])) for l in lines[1:]) > 4.5
    assert therapist.post(f"/sessions/{sid}/stop").status_code == 409


def test_sessions_refuse_plans_beyond_the_patient_and_a_device_not_homed(server, therapist):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 4})
    r = therapist.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN})
    assert r.status_code == 422 and r.json()["error"]["code"] == "plan_out_of_limits"
    assert therapist.post("/sessions", {"patient_id": 999999, "plan": SHORT_PLAN}).status_code == 404
    assert therapist.post("/sessions", {"patient_id": "one", "plan": SHORT_PLAN}).status_code == 400
    q = new_patient(therapist)
    sid = therapist.post("/sessions", {"patient_id": q["id"], "plan": SHORT_PLAN}).json()["id"]
    therapist.make_ready()
    assert therapist.post("/device/disable").status_code == 200
    therapist.wait_device("idle")
    r = therapist.post(f"/sessions/{sid}/start")
    assert r.status_code == 409 and "idle" in r.json()["error"]["message"]


def test_estop_during_motion_latches_until_reset(server, therapist, observer):
    therapist.make_ready()
    p = new_patient(therapist)
    sid = therapist.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=3)}).json()["id"]
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    time.sleep(0.5)
    r = observer.post("/device/estop")  # any role may stop
    assert r.status_code == 200
    d = therapist.wait_device("aborted", timeout=2)
    assert "estop" in d["faults"] and d["latched"]
    time.sleep(0.5)
    d = therapist.device()
    assert all(x["state"] != "operation_enabled" for x in d["drives"])
    s = therapist.wait_session(sid, {"aborted"})
    assert any(e["kind"] == "estop" for e in s["events"])
    assert therapist.post("/device/home").status_code == 409
    assert therapist.post("/device/reset").status_code == 200
    assert therapist.device()["state"] == "idle"
    therapist.make_ready()


def test_metrics_are_prometheus_text(server, observer):
    r = observer.get("/metrics")
    assert r.status_code == 200 and r.headers["Content-Type"].startswith("text/plain")
    text = r.text
    for name in ["ankled_loop_overruns_total", "ankled_loop_jitter_p99_us", "ankled_bus_load_ratio",
                 "ankled_can_frames_received_total", "ankled_sessions_started_total", "ankled_http_responses_total"]:
        assert name in text, name
    load = float([l for l in text.splitlines() if l.startswith("ankled_bus_load_ratio")][0].split()[1])
    assert 0.5 < load < 0.8
