"""The active sessions' results in the clinic's record (docs/clinic.md): a robot's
StrengthReport goes through its outbox like its summaries. Run while the records service is
away, it is written when the service comes, once: one row of `strength_reports` per session
and one of `strength_results` per contraction or stroke, equal to the robot's REST record;
the outbox empties, and a restarted service changes no row."""
import pytest

from conftest import Records, wait_until
from robots import Robot, next_domain

ISOKINETIC = {"mode": "isokinetic", "side": "left", "speed_deg_s": 20.0, "positive_deg": 8.0,
              "negative_deg": 8.0, "repetitions": 2, "rest_s": 0.2,
              "negative_stroke": "eccentric"}


def run_active(robot, active):
    t = robot.therapist
    t.make_ready()
    r = t.post("/sessions", {"patient_id": robot.patient["id"], "active": active})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert t.post(f"/sessions/{sid}/start").status_code == 200
    session = t.wait_session(sid, ("completed", "stopped", "aborted"), timeout=90)
    assert session["state"] == "completed", session["end_reason"]
    return session


def test_strength_reports_come_through_the_outbox_exactly_once(db, tmp_path):
    domain = next_domain()
    robot = Robot(tmp_path, f"ward-s-{domain}", domain)
    records = None
    try:
        # The service away: only the robot's outbox keeps these.
        first = run_active(robot, ISOKINETIC)
        passive = robot.run_session(1)
        second = run_active(robot, dict(ISOKINETIC, side="right", repetitions=1))
        assert robot.outbox_size() > 0

        records = Records(db, domain)
        wait_until(lambda: robot.outbox_size() == 0, "the outbox acknowledged", timeout=90)
        device = f"(SELECT id FROM devices WHERE device_id = '{robot.device_id}')"
        reports = db.rows("SELECT session_id, patient_pseudonym, outcome, end_reason, mode, side, "
                          "started_by, work_positive_j, "
                          "extract(epoch FROM started_at), extract(epoch FROM ended_at) "
                          f"FROM strength_reports WHERE device = {device} ORDER BY 1")
        assert [int(r[0]) for r in reports] == [first["id"], second["id"]]
        for row, session in zip(reports, (first, second)):
            assert row[1:7] == [robot.patient["pseudonym"], "completed", "completed",
                                "isokinetic", session["active"]["side"], "therapist"]
            # REST's summary adds its results rounded to 0.01; DDS has the loop's numbers.
            strokes = len(session["active_results"]) / 2
            assert float(row[7]) == pytest.approx(session["active_summary"]["positive"]["work_j"],
                                                  abs=0.006 * strokes)
            assert float(row[8]) == pytest.approx(session["started_at"], abs=1e-3)
            assert float(row[9]) == pytest.approx(session["ended_at"], abs=1e-3)
        results = db.rows("SELECT session_id, position, direction, contraction, peak_nm, "
                          "mean_nm, work_j, mean_speed_deg_s, time_to_peak_s IS NULL "
                          f"FROM strength_results WHERE device = {device} ORDER BY 1, 2")
        expected = [(s["id"], i + 1, x) for s in (first, second)
                    for i, x in enumerate(s["active_results"])]
        assert len(results) == len(expected) == 6
        for row, (sid, position, rest) in zip(results, expected):
            assert (int(row[0]), int(row[1]), row[2], row[3]) == (
                sid, position, "plantarflexion" if rest["sign"] > 0 else "dorsiflexion",
                rest["contraction"])
            for column, key in ((4, "peak_nm"), (5, "mean_nm"), (6, "work_j"),
                                (7, "mean_speed_deg_s")):
                assert float(row[column]) == pytest.approx(rest[key], abs=0.006), key
            assert row[8] == "t", "NaN on DDS (not an isokinetic measure) is NULL"
        # The passive session between them is recorded as before, and has no strength report.
        assert db.count("session_summaries", f"device = {device}") == 1
        assert db.count("strength_reports", f"session_id = {passive['id']}") == 0
        before = db.rows("SELECT * FROM strength_results ORDER BY 1, 2, 3")

        # Sent again (a restarted service meets the robot again): nothing changes.
        stats = records.stop()
        assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
        records = Records(db, domain)
        robot.restart()
        wait_until(lambda: db.count("devices") == 1 and robot.outbox_size() == 0, "met again")
        run_active(robot, dict(ISOKINETIC, repetitions=1))
        wait_until(lambda: db.count("strength_reports") == 3, "the third strength report")
        wait_until(lambda: robot.outbox_size() == 0, "the third acknowledged")
        assert db.rows("SELECT * FROM strength_results WHERE session_id <> "
                       f"(SELECT max(session_id) FROM strength_reports) ORDER BY 1, 2, 3") == before
        assert db.count("strength_results") == 8
        assert db.count("conflicts") == 0
    finally:
        stats = records.stop() if records else None
        robot.stop()
    assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
