"""docs/clinic.md's analyst queries over weeks (clinic.records runs them on the sessions of one
test, which all fall in one week): a records database migrated by ankle-records, then sessions
and repetitions of two patients on three robots (one of them re-imaged: another store instance,
the same device id) over four ISO weeks, with the edges an analyst's week has: Sunday 23:59 and
Monday 00:00 UTC, and the ISO year's turn (2027-01-01 is in 2026-W53). The queries, as written in
the docs, return per patient and week the sessions and robots, and the repetitions after warm-up
and their mean range of motion, that Python's ISO calendar gives."""
import calendar
import subprocess
import time

import pytest

from conftest import RECORDS
from test_records import analyst_queries

DEVICES = [("11111111-1111-4111-8111-111111111111", "ward-a"),
           ("22222222-2222-4222-8222-222222222222", "ward-b"),
           ("33333333-3333-4333-8333-333333333333", "ward-a")]  # ward-a re-imaged


def utc(text):
    return calendar.timegm(time.strptime(text, "%Y-%m-%d %H:%M:%S"))


# (device row, session id, patient, started at, [(ended at, warmup, rom +, rom -)])
SESSIONS = [
    (1, 1, "P-1", "2026-12-13 23:50:00", [("2026-12-13 23:59:00", True, 10.0, 8.0),
                                          ("2026-12-14 00:00:00", False, 20.0, 15.0)]),
    (2, 1, "P-1", "2026-12-14 09:00:00", [("2026-12-14 09:05:00", False, 22.0, 16.0)]),
    (1, 2, "P-1", "2026-12-20 23:59:00", [("2026-12-20 23:59:30", False, 24.0, 17.0)]),
    (3, 1, "P-1", "2026-12-31 10:00:00", [("2026-12-31 10:05:00", False, 26.0, 18.5)]),
    (2, 2, "P-1", "2027-01-01 10:00:00", [("2027-01-01 10:05:00", False, 28.0, 19.0),
                                          ("2027-01-01 10:06:00", False, 27.0, 18.0)]),
    (3, 2, "P-1", "2027-01-04 00:00:00", [("2027-01-04 00:01:00", False, 30.0, 20.0)]),
    (2, 3, "P-2", "2026-12-14 10:00:00", [("2026-12-14 10:05:00", False, 12.0, 9.0),
                                          ("2026-12-14 10:06:00", False, 13.0, 10.0)]),
]


def iso_week(unix_s):
    return time.strftime("%G-W%V", time.gmtime(unix_s))


def fill(db):
    rows = []
    for instance, device_id in DEVICES:
        rows.append("INSERT INTO devices(store_instance, device_id, model, software_version, mode, "
                    f"can_interface) VALUES ('{instance}', '{device_id}', 'm', 'v', 'simulated', '')")
    for device, sid, patient, started, reps in SESSIONS:
        start = utc(started)
        end = max(utc(r[0]) for r in reps)
        rows.append(f"INSERT INTO sessions(device, session_id, patient_pseudonym) VALUES "
                    f"({device}, {sid}, '{patient}')")
        rows.append(
            "INSERT INTO session_summaries(device, session_id, patient_pseudonym, outcome, profile, "
            "motion, cycles_planned, repetitions, fluctuations, safety_events, started_at, "
            f"ended_at, started_by, warmup_cycles, sample) VALUES ({device}, {sid}, '{patient}', "
            f"'completed', 'blended', 'plantarflexion_dorsiflexion', {len(reps)}, {len(reps)}, 0, "
            f"0, to_timestamp({start}), to_timestamp({end}), 't', 0, '{{}}')")
        for idx, (ended, warmup, rom_pos, rom_neg) in enumerate(reps):
            rows.append(
                "INSERT INTO repetition_reports(device, session_id, idx, patient_pseudonym, "
                "warmup, paused, rom_positive_deg, rom_negative_deg, fluctuations, sparc, ldlj, "
                "ended_at, started_by, profile, motion, sample) VALUES "
                f"({device}, {sid}, {idx}, '{patient}', {str(warmup).lower()}, false, {rom_pos}, "
                f"{rom_neg}, 0, '{{}}', '{{}}', to_timestamp({utc(ended)}), 't', 'blended', "
                f"'plantarflexion_dorsiflexion', '{{}}')")
    db.rows(";\n".join(rows))


def test_the_analyst_queries_count_weeks_robots_and_rom_as_the_iso_calendar(db):
    r = subprocess.run([RECORDS, "--database", db.conninfo, "--migrate-only"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    fill(db)
    per_week, rom = analyst_queries()

    sessions, robots = {}, {}
    for device, _, patient, started, _ in SESSIONS:
        key = (patient, iso_week(utc(started)))
        sessions[key] = sessions.get(key, 0) + 1
        robots.setdefault(key, set()).add(DEVICES[device - 1][1])
    expected = [[p, w, str(n), str(len(robots[(p, w)]))] for (p, w), n in sorted(sessions.items())]
    assert db.rows(per_week) == expected
    # The weeks the data was made to straddle are there: Sunday night and Monday apart, the
    # ISO year 2026's week 53 holding 2027-01-01, the re-imaged ward-a one robot with its old self.
    assert ["P-1", "2026-W50", "1", "1"] in expected and ["P-1", "2026-W51", "2", "2"] in expected
    assert ["P-1", "2026-W53", "2", "2"] in expected and ["P-1", "2027-W01", "1", "1"] in expected

    reps = {}
    for _, _, patient, _, rs in SESSIONS:
        for ended, warmup, rom_pos, rom_neg in rs:
            if not warmup:
                reps.setdefault((patient, iso_week(utc(ended))), []).append((rom_pos, rom_neg))
    got = db.rows(rom)
    assert [(g[0], g[1], int(g[2])) for g in got] == [(p, w, len(v))
                                                      for (p, w), v in sorted(reps.items())]
    for g, (_, v) in zip(got, sorted(reps.items())):
        assert float(g[3]) == pytest.approx(round(sum(x[0] for x in v) / len(v), 2), abs=1e-9)
        assert float(g[4]) == pytest.approx(round(sum(x[1] for x in v) / len(v), 2), abs=1e-9)
    # The warm-up repetition on Sunday 23:59 is not counted; Monday 00:00's opens the next week.
    assert not any(g[1] == "2026-W50" for g in got if g[0] == "P-1")
