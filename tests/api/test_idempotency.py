"""POST /sessions with an Idempotency-Key (issue 28 finding 9, docs/api.md "Idempotent session
creation"): a double tap or a retry makes one session; the first status and body answer every
repeat; the same key with another body is 422; keys are the user's own."""
import threading

from conftest import SHORT_PLAN, new_patient


def sessions_of(client, patient_id):
    return [s for s in client.get("/sessions").json() if s["patient_id"] == patient_id]


def test_a_repeat_gets_the_first_answer_and_makes_no_second_session(therapist):
    p = new_patient(therapist)
    body = {"patient_id": p["id"], "plan": SHORT_PLAN}
    first = therapist.post("/sessions", body, headers={"Idempotency-Key": "tap-1"})
    assert first.status_code == 201, first.text
    again = therapist.post("/sessions", body, headers={"Idempotency-Key": "tap-1"})
    assert again.status_code == 201 and again.json() == first.json()
    assert again.headers.get("Idempotent-Replayed") == "true"
    assert len(sessions_of(therapist, p["id"])) == 1
    # Without a key every POST is a new session.
    assert therapist.post("/sessions", body).status_code == 201
    assert len(sessions_of(therapist, p["id"])) == 2


def test_the_same_key_with_another_body_is_422_and_a_refusal_is_replayed_too(therapist):
    p = new_patient(therapist, rom_limits_deg={"plantarflexion": 3.0})
    body = {"patient_id": p["id"], "plan": SHORT_PLAN}  # 5° over a 3° limit: refused
    first = therapist.post("/sessions", body, headers={"Idempotency-Key": "tap-2"})
    assert first.status_code == 422 and first.json()["error"]["code"] == "plan_out_of_limits"
    again = therapist.post("/sessions", body, headers={"Idempotency-Key": "tap-2"})
    assert again.status_code == 422 and again.json() == first.json()
    other = dict(body, plan=dict(SHORT_PLAN, amplitude_deg=2.0, amplitude_neg_deg=2.0))
    r = therapist.post("/sessions", other, headers={"Idempotency-Key": "tap-2"})
    assert r.status_code == 422 and r.json()["error"]["code"] == "idempotency_key_reused", r.text
    assert sessions_of(therapist, p["id"]) == []
    bad = therapist.post("/sessions", body, headers={"Idempotency-Key": "a b"})
    assert bad.status_code == 400 and bad.json()["error"]["field"] == "Idempotency-Key"


def test_keys_are_the_users_own(therapist, admin):
    p = new_patient(therapist)
    body = {"patient_id": p["id"], "plan": SHORT_PLAN}
    mine = therapist.post("/sessions", body, headers={"Idempotency-Key": "shared"})
    theirs = admin.post("/sessions", body, headers={"Idempotency-Key": "shared"})
    assert mine.status_code == theirs.status_code == 201
    assert mine.json()["id"] != theirs.json()["id"]


def test_a_double_tap_at_once_makes_one_session(therapist):
    p = new_patient(therapist)
    body = {"patient_id": p["id"], "plan": SHORT_PLAN}
    answers = []

    def tap():
        answers.append(therapist.post("/sessions", body, headers={"Idempotency-Key": "tap-3"}))

    taps = [threading.Thread(target=tap) for _ in range(2)]
    for t in taps:
        t.start()
    for t in taps:
        t.join()
    assert [a.status_code for a in answers] == [201, 201]
    assert answers[0].json()["id"] == answers[1].json()["id"]
    assert len(sessions_of(therapist, p["id"])) == 1
