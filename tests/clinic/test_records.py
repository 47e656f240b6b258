"""Every robot's topics into PostgreSQL exactly once (docs/clinic.md): two real robots
(`ankled` on the simulated device, distinct ports and device ids, the same session ids) run
sessions and an e-stop; every session, repetition report, summary and safety event is in the
records database once, with REST's values, and acknowledged, so that the robots' outboxes
empty; a restarted service adds nothing; neither does one killed with SIGKILL mid-write."""
import os
import signal
import time

import pytest

from conftest import Records, robot, wait_until

RECORD_TABLES = {
    "devices": "SELECT store_instance, device_id, model, mode FROM devices",
    "sessions": "SELECT d.device_id, s.session_id, s.patient_pseudonym, s.state, s.cycle "
                "FROM sessions s JOIN devices d ON d.id = s.device",
    "repetition_reports": "SELECT d.device_id, r.session_id, r.idx, r.sample FROM "
                          "repetition_reports r JOIN devices d ON d.id = r.device",
    "session_summaries": "SELECT d.device_id, s.session_id, s.sample FROM session_summaries s "
                         "JOIN devices d ON d.id = s.device",
    "safety_events": "SELECT d.device_id, e.sample FROM safety_events e "
                     "JOIN devices d ON d.id = e.device",
    "conflicts": "SELECT topic, stored, received FROM conflicts",
}


def snapshot(db):
    return {t: sorted(map(tuple, db.rows(sql))) for t, sql in RECORD_TABLES.items()}


def summaries(db, device_id):
    return int(db.value(f"SELECT count(*) FROM session_summaries s JOIN devices d ON "
                        f"d.id = s.device WHERE d.device_id = '{device_id}'"))


def check_against_rest(db, robot, sid):
    """The session's rows equal what the robot's REST API says, each exactly once."""
    session = robot.session(sid)
    rows = db.rows(
        "SELECT r.idx, r.rom_positive_deg, r.peak_force_n, extract(epoch FROM r.ended_at), "
        "r.patient_pseudonym, r.started_by FROM repetition_reports r JOIN devices d ON "
        f"d.id = r.device WHERE d.device_id = '{robot.device_id}' AND r.session_id = {sid} "
        "ORDER BY r.idx")
    assert [int(r[0]) for r in rows] == list(range(len(session["repetitions"])))
    for row, rest in zip(rows, session["repetitions"]):
        assert float(row[1]) == pytest.approx(rest["rom_positive_deg"])
        assert float(row[2]) == pytest.approx(rest["peak_force_n"])
        assert float(row[3]) == pytest.approx(rest["ended_unix_s"], abs=1e-5)
        assert row[4] == robot.patient["pseudonym"] and row[5] == "therapist"
    (summary,) = db.rows(
        "SELECT s.outcome, s.repetitions, extract(epoch FROM s.started_at), "
        "extract(epoch FROM s.ended_at), s.patient_pseudonym FROM session_summaries s "
        f"JOIN devices d ON d.id = s.device WHERE d.device_id = '{robot.device_id}' "
        f"AND s.session_id = {sid}")
    assert summary[0] == session["state"] and int(summary[1]) == len(session["repetitions"])
    assert float(summary[2]) == pytest.approx(session["started_at"], abs=1e-5)
    assert float(summary[3]) == pytest.approx(session["ended_at"], abs=1e-5)
    assert summary[4] == robot.patient["pseudonym"]


def devices_seen_since(db, when):
    return int(db.value(f"SELECT count(*) FROM devices WHERE last_seen > to_timestamp({when})"))


def restart_and_settle(db, domain, robots):
    """A new service on the same database, once it has met every robot again (and so received
    their histories' resends)."""
    started = time.time()
    records = Records(db, domain)
    wait_until(lambda: devices_seen_since(db, started) == len(robots), "every robot met again")
    time.sleep(3)  # the other topics' resends follow the identity's within a discovery
    return records


def analyst_queries():
    """docs/clinic.md's queries, as written there."""
    with open(os.path.join(os.path.dirname(__file__), "..", "..", "docs", "clinic.md")) as f:
        section = f.read().split("## Questions an analyst asks", 1)[1].split("\n## ", 1)[0]
    blocks = [b.split("\n```", 1)[0] for b in section.split("```sql\n")[1:]]
    assert len(blocks) == 2, blocks
    return blocks


def iso_week(unix_s):
    return time.strftime("%G-W%V", time.gmtime(unix_s))


def check_analyst_queries(db, pseudonym, sessions):
    """The sessions per week across robots and the ROM per week equal what REST says."""
    per_week, rom = analyst_queries()
    expected = {}
    for s in sessions:
        expected.setdefault(iso_week(s["started_at"]), []).append(s)
    assert [r for r in db.rows(per_week) if r[0] == pseudonym] == [
        [pseudonym, week, str(len(ss)), "2"] for week, ss in sorted(expected.items())]
    reps = {}
    for s in sessions:
        for rep in s["repetitions"]:
            if not rep.get("warmup", False):
                reps.setdefault(iso_week(rep["ended_unix_s"]), []).append(rep)
    rows = [r for r in db.rows(rom) if r[0] == pseudonym]
    assert [(r[1], int(r[2])) for r in rows] == [(w, len(v)) for w, v in sorted(reps.items())]
    for row, (week, rs) in zip(rows, sorted(reps.items())):
        assert float(row[3]) == pytest.approx(
            sum(r["rom_positive_deg"] for r in rs) / len(rs), abs=0.006)
        assert float(row[4]) == pytest.approx(
            sum(r["rom_negative_deg"] for r in rs) / len(rs), abs=0.006)


def test_two_robots_each_session_report_summary_and_event_once(clinic, db):
    # One patient treated on both robots, registered on each under the same pseudonym.
    pseudonym = f"P-clinic-{os.getpid()}-{clinic['domain']}"
    a = robot(clinic, "ward-a", pseudonym=pseudonym)
    b = robot(clinic, "ward-b", pseudonym=pseudonym)
    done = {a.device_id: [], b.device_id: []}
    for r, cycles in ((a, 2), (b, 3), (a, 1), (b, 2)):
        done[r.device_id].append(r.run_session(cycles)["id"])
    # Both robots count their sessions from 1: the device keeps them apart.
    assert done[a.device_id] == done[b.device_id] == [1, 2]
    # An e-stop on robot a, mid-session: the safety event and the aborted session's summary.
    sid = a.start_session(5)
    a.therapist.wait_session(sid, ("running",))
    assert a.therapist.post("/device/estop").status_code == 200
    a.therapist.wait_session(sid, ("aborted",))
    done[a.device_id].append(sid)

    wait_until(lambda: summaries(db, a.device_id) == 3 and summaries(db, b.device_id) == 2,
               "every session's summary in the records database")
    for r in (a, b):
        for s in done[r.device_id]:
            check_against_rest(db, r, s)
    assert db.count("sessions") == 5 and db.count("devices") == 2
    estops = db.rows("SELECT e.session_id FROM safety_events e JOIN devices d ON "
                     f"d.id = e.device WHERE d.device_id = '{a.device_id}' AND e.kind = 'estop'")
    assert estops == [[str(sid)]]
    assert db.count("conflicts") == 0
    assert db.count("device_states") >= 2
    check_analyst_queries(db, pseudonym, [r.session(s) for r in (a, b) for s in done[r.device_id]])
    # Every record acknowledged: each robot's outbox is empty.
    wait_until(lambda: a.outbox_size() == 0 and b.outbox_size() == 0, "the outboxes emptied")
    before = snapshot(db)
    stats = clinic["records"].stop()
    assert stats["rejected"] == 0 and stats["conflicts"] == 0, clinic["records"].stderr()
    assert stats["acknowledged"] >= a.outbox_seqs() + b.outbox_seqs() > 0

    # A restarted service receives the robots' DeviceState histories again, and no record
    # (every one acknowledged): nothing new.
    clinic["records"] = restart_and_settle(db, clinic["domain"], clinic["robots"])
    again = clinic["records"].stop()
    assert again["acknowledged"] == 0, clinic["records"].stderr()
    assert again["rejected"] == 0 and again["conflicts"] == 0
    assert snapshot(db) == before


def test_a_service_killed_mid_write_loses_and_doubles_nothing(clinic, db):
    a, b = robot(clinic, "ward-c"), robot(clinic, "ward-d")
    a.run_session(2)
    sid = b.start_session(6)
    # Killed while b's reports are being written, then started again while b still runs.
    b_reports = f"session_id = {sid} AND device = (SELECT id FROM devices WHERE device_id = " \
                f"'{b.device_id}')"
    # The session's dead-man is fed meanwhile, as the tablet would.
    wait_until(lambda: b.therapist.keepalive() and db.count("repetition_reports", b_reports) >= 2,
               "b's first reports written")
    clinic["records"].stop(signal.SIGKILL)
    clinic["records"] = Records(db, clinic["domain"])
    b.therapist.wait_session(sid, ("completed",), timeout=90)
    sid2 = a.start_session(1)
    clinic["records"].stop(signal.SIGKILL)  # and once more, with a session in flight
    a.therapist.wait_session(sid2, ("completed",), timeout=90)
    clinic["records"] = restart_and_settle(db, clinic["domain"], clinic["robots"])
    wait_until(lambda: summaries(db, a.device_id) == 2 and summaries(db, b.device_id) == 1,
               "every summary after the kills")
    for r, sids in ((a, (1, sid2)), (b, (sid,))):
        for s in sids:
            check_against_rest(db, r, s)
    assert db.count("conflicts") == 0
    wait_until(lambda: a.outbox_size() == 0 and b.outbox_size() == 0, "the outboxes emptied")
    before = snapshot(db)
    stats = clinic["records"].stop()
    assert stats["rejected"] == 0, clinic["records"].stderr()
    assert snapshot(db) == before
