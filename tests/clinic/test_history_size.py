"""A patient's history too long for one DDS sample (docs/clinic.md, "History from every
robot"): the history holds their newest 30 session summaries and 10 assessments, each with notes
up to the robot's bound of 4000 bytes. Notes of 4000 control characters (which the robot accepts)
are 24 000 bytes each once escaped in JSON, so the whole is about a megabyte. Sent whole, it went
in some twenty fragments, and Fast DDS 2.9's reader aborted both robots on it (an assertion in
DataReaderHistory::update_instance_nts, eProsima/Fast-DDS#4261). The records service now sends
the newest entries that fit one sample of at most 60 000 bytes (dds::kMaxSampleTextBytes) and
counts the rest: robot b shows those newest ones whole, in order, every note intact, and both
robots are still running.

The 29 older sessions and 9 older assessments are copies of a real one of each, made in
PostgreSQL (a session of its own each, under its own id and an earlier start), as the service
would hold them from another robot's past; the real ones' notes are edited on robot a, which
makes the service send the patient again."""
import json
import time

from conftest import robot, wait_until
from test_history import ENDS, SIM, by_pseudonym, run_assessment

NOTES = "\x01" * 4000  # the robot's bound, each byte escaped in JSON as \u0001
UDP_PAYLOAD = 65507  # the largest datagram on IPv4


def copy_sql(table, device, session_id, copies, offset, extra=""):
    """`copies` copies of a session's row of `table` in PostgreSQL, the k-th under session id
    `session_id` + `offset` + k and (`extra`) started k hours earlier."""
    return (f"INSERT INTO {table} SELECT (jsonb_populate_record(NULL::{table}, to_jsonb(t) || "
            f"jsonb_build_object('session_id', t.session_id + {offset} + k{extra}))).* "
            f"FROM {table} t, generate_series(1, {copies}) k "
            f"WHERE t.device = {device} AND t.session_id = {session_id}")


def copy_session(db, device, session_id, copies, table, offset):
    """The session's row (with the worst notes) and its summary's or assessment's row in `table`,
    copied: each copy's sample says its own id and start, as the robot reads them."""
    db.rows(copy_sql("sessions", device, session_id, copies, offset,
                     ", 'notes', repeat(chr(1), 4000), 'notes_seq', 1, 'side', 'left'"))
    db.rows(copy_sql(table, device, session_id, copies, offset,
                     ", 'started_at', t.started_at - k * interval '1 hour', 'sample', t.sample || "
                     f"jsonb_build_object('session_id', t.session_id + {offset} + k, "
                     "'started_unix_s', (t.sample->>'started_unix_s')::float8 - 3600 * k)"))


def test_a_history_of_a_megabyte_reaches_the_other_robot_cut_to_its_newest(clinic, db):
    a = robot(clinic, "ward-s", config=SIM)
    b = robot(clinic, "ward-t", config=SIM)
    r = a.therapist.post("/patients", {"pseudonym": f"P-big-{clinic['domain']}",
                                       "rom_limits_deg": {"plantarflexion": 20,
                                                          "dorsiflexion": 15}})
    assert r.status_code == 201, r.text
    a.patient = r.json()
    pseudonym = a.patient["pseudonym"]
    therapy = a.run_session(2)
    assessed = run_assessment(a, a.patient)
    wait_until(lambda: db.count("session_summaries", f"session_id = {therapy['id']}") == 1
               and db.count("assessments", f"session_id = {assessed['id']}") == 1,
               "a's summary and assessment in PostgreSQL")
    device = int(db.value(f"SELECT id FROM devices WHERE device_id = '{a.device_id}'"))
    copy_session(db, device, therapy["id"], 29, "session_summaries", 1000)
    copy_session(db, device, assessed["id"], 9, "assessments", 2000)
    wait_until(lambda: by_pseudonym(b, pseudonym) is not None, "the patient on robot b")
    on_b = by_pseudonym(b, pseudonym)

    # The real sessions' notes at the bound: the service sends the patient again after each.
    edited_at = time.monotonic()
    for done in (assessed, therapy):
        r = a.therapist.patch(f"/sessions/{done['id']}", {"notes": NOTES, "side": "left"})
        assert r.status_code == 200, r.text
    size = int(db.value(
        "SELECT octet_length(string_agg((sample || clinical_details(device, session_id))::text, "
        "',')) FROM (SELECT device, session_id, sample FROM session_summaries WHERE "
        f"patient_pseudonym = '{pseudonym}' UNION ALL SELECT device, session_id, sample FROM "
        f"assessments WHERE patient_pseudonym = '{pseudonym}') AS h"))
    assert size > 10 * UDP_PAYLOAD, size  # fragmented, not one datagram

    def on_b_sessions():
        return b.therapist.get(f"/patients/{on_b['id']}/clinic-sessions").json()

    def on_b_assessments():
        return [s for s in b.therapist.get(f"/patients/{on_b['id']}/assessments").json()
                if s.get("robot") == a.device_id]

    # Newest first: the assessment (made after the therapy session), the therapy session, then
    # their copies an hour apart, interleaved.
    made = sorted([(assessed["started_at"], "a", assessed["id"]),
                   (therapy["started_at"], "s", therapy["id"])] +
                  [(therapy["started_at"] - 3600 * k, "s", therapy["id"] + 1000 + k)
                   for k in range(1, 30)] +
                  [(assessed["started_at"] - 3600 * k, "a", assessed["id"] + 2000 + k)
                   for k in range(1, 10)], reverse=True)

    def shown():
        return on_b_sessions(), on_b_assessments()

    def newest_with_notes():
        sessions, assessments = shown()
        return (assessments and assessments[0]["id"] == assessed["id"]
                and assessments[0]["notes"] == NOTES
                and (not sessions or sessions[0]["notes"] == NOTES))
    wait_until(newest_with_notes, "the newest of the history, its notes intact, on robot b",
               timeout=60)
    took_s = time.monotonic() - edited_at
    sessions, assessments = shown()
    kept = len(sessions) + len(assessments)
    # What came is the newest `kept` of the whole, each whole; the rest stayed behind.
    newest = made[:kept]
    assert [s["session_id"] for s in sessions] == [i for _, k, i in newest if k == "s"]
    assert [s["id"] for s in assessments] == [i for _, k, i in newest if k == "a"]
    assert all(s["notes"] == NOTES for s in sessions + assessments)
    assert len(json.dumps(sessions + assessments)) < 60000
    for direction in ENDS:
        assert assessments[0]["assessment_result"]["curves"][direction] == \
            assessed["assessment_result"]["curves"][direction]
    print(f"\nClinicPatient history of {size} bytes: {kept} newest entries of {len(made)} on "
          f"robot b {took_s:.2f} s after the edit on robot a")
    # Both robots still run, and b's own lists hold none of it as b's.
    for r in (a, b):
        assert r.server.proc.poll() is None, f"{r.device_id} stopped"
        assert r.therapist.get("/device").status_code == 200
    assert b.therapist.get(f"/sessions?patient_id={on_b['id']}").json() == []
