"""The same pseudonym registered on two robots while apart (docs/clinic.md, "The same pseudonym on
two robots"): two clinic patients, flagged as possible duplicates in PostgreSQL, in the clinic
view's JSON and on each robot, until a therapist confirms they are one person; then one clinic
patient by the stated rule (the more restrictive limits, the later of the other fields), and on
every robot one patient, whose name stays where it was entered and whose sessions stay."""
import contextlib
import json
import os

import requests

from conftest import Records, stop_all, wait_until
from robots import Robot, next_domain
from test_patients import robot_db
from test_view import PASSWORD, add_user


def of_pseudonym(robot, pseudonym):
    return [p for p in robot.therapist.get("/patients").json() if p["pseudonym"] == pseudonym]


def clinic_rows(db, pseudonym):
    """(origin_instance, local_id, merged_into, rom_limits_deg, affected_side) by clinic row."""
    return [(o, int(i), m, json.loads(rom), side) for o, i, m, rom, side in db.rows(
        "SELECT origin_instance, local_id, coalesce(merged_into::text, ''), rom_limits_deg, "
        f"affected_side FROM clinic_patients WHERE pseudonym = '{pseudonym}' ORDER BY id")]


@contextlib.contextmanager
def two_robots_apart(db, tmp_path, names):
    """Two robots on a domain of their own with no records service (apart from the clinic) and
    start(), which starts the service with its view (user "head", an admin); all stopped at
    the end, and no sample the service rejected."""
    accounts = tmp_path / "clinic-accounts.db"
    add_user(accounts, "head", "admin")
    domain = next_domain()
    started = []
    robots = []
    try:
        robots += [Robot(tmp_path, f"{name}-{domain}", domain) for name in names]

        def start():
            started.append(Records(db, domain, "--listen", "127.0.0.1:0", "--accounts",
                                   str(accounts)))
            return started[0]
        yield domain, robots, start
    finally:
        if started:
            stats = stop_all(started[0], robots)
            assert stats["rejected"] == 0, started[0].stderr()
        else:
            for r in robots:
                r.stop()


def flag(robot, patient_id):
    """The patient's possible duplicates, as the robot shows them."""
    return robot.therapist.get(f"/patients/{patient_id}").json()["clinic"]["possible_duplicates"]


def view_patients(records):
    """The clinic view's patients list, as its admin reads it."""
    base = f"http://127.0.0.1:{records.view_port}/records/v1"
    token = requests.post(base + "/auth/login", json={"username": "head", "password": PASSWORD},
                          timeout=30).json()["token"]
    return requests.get(base + "/clinic/patients", timeout=30,
                        headers={"Authorization": "Bearer " + token}).json()


def test_the_same_pseudonym_on_two_robots_apart_is_one_patient_once_a_therapist_confirms(
        db, tmp_path):
    with two_robots_apart(db, tmp_path, ("ward-s", "ward-t")) as (domain, (a, b), start):
        # Apart: no records service while both register P-X, with names and limits of their own.
        pseudonym = f"P-X-{domain}-{os.getpid()}"
        on_a = a.therapist.post("/patients", {
            "pseudonym": pseudonym, "display_name": "Ada on A", "affected_side": "left",
            "rom_limits_deg": {"plantarflexion": 25, "dorsiflexion": 12}})
        assert on_a.status_code == 201, on_a.text
        on_a = on_a.json()
        on_b = b.therapist.post("/patients", {
            "pseudonym": pseudonym, "display_name": "Ada on B", "affected_side": "right",
            "rom_limits_deg": {"plantarflexion": 18, "dorsiflexion": 20}})
        assert on_b.status_code == 201, on_b.text
        on_b = on_b.json()
        assert on_a["rom_limits_deg"]["inversion"] > 14 and on_b["rom_limits_deg"]["eversion"] > 7
        # A session of each patient, made apart: none may be lost by the merge.
        b.patient = on_b
        session_b = b.run_session(1)["id"]

        records = start()
        wait_until(lambda: len(clinic_rows(db, pseudonym)) == 2, "both clinic patients")
        id_a = {"origin_instance": a.store_instance(), "local_id": on_a["id"]}
        id_b = {"origin_instance": b.store_instance(), "local_id": on_b["id"]}
        # Flagged in PostgreSQL, each as the other's possible duplicate.
        assert int(db.value("SELECT count(*) FROM clinic_possible_duplicates WHERE pseudonym = "
                            f"'{pseudonym}'")) == 2

        # On each robot: the patient shows the other robot's as a possible duplicate, and is the
        # only patient of that pseudonym there.
        wait_until(lambda: flag(a, on_a["id"]) == [{"clinic_id": id_b, "robot": b.device_id}],
                   "a's patient flagged")
        wait_until(lambda: flag(b, on_b["id"]) == [{"clinic_id": id_a, "robot": a.device_id}],
                   "b's patient flagged")
        assert len(of_pseudonym(a, pseudonym)) == 1 and len(of_pseudonym(b, pseudonym)) == 1
        assert of_pseudonym(a, pseudonym)[0]["clinic"]["possible_duplicates"] == flag(
            a, on_a["id"])

        # The clinic view lists the pseudonym with its two clinic patients.
        listed = [p for p in view_patients(records) if p["patient_pseudonym"] == pseudonym]
        assert len(listed) == 1, listed
        assert sorted((d["robot"], d["clinic_id"]["local_id"])
                      for d in listed[0]["possible_duplicates"]) == \
            sorted([(a.device_id, on_a["id"]), (b.device_id, on_b["id"])])

        # Until confirmed they stay two: b's later change of the limits merges into b's only.
        assert b.therapist.patch(f"/patients/{on_b['id']}",
                                 {"rom_limits_deg": {"inversion": 14}}).status_code == 200
        wait_until(lambda: b.outbox_size() == 0, "b's change acknowledged")
        rows = clinic_rows(db, pseudonym)
        assert [m for *_, m, _, _ in rows] == ["", ""], rows
        assert {r[0]: r[3]["inversion"] for r in rows} == {
            id_a["origin_instance"]: on_a["rom_limits_deg"]["inversion"],
            id_b["origin_instance"]: 14}

        # Only a therapist confirms, and only a flagged patient.
        observer = b.server.login("observer")
        path = f"/patients/{on_b['id']}/clinic-duplicate/confirm"
        assert observer.post(path, {"other": id_a}).status_code == 403
        wrong = b.therapist.post(path, {"other": dict(id_a, local_id=on_a["id"] + 100)})
        assert wrong.status_code == 409 and wrong.json()["error"]["code"] == \
            "not_a_possible_duplicate", wrong.text
        assert b.therapist.post(path, {"other": "P-X"}).status_code == 400
        r = b.therapist.post(path, {"other": id_a})
        assert r.status_code == 200, r.text
        assert r.json()["clinic"]["same_person_confirmed"] == {"clinic_id": id_a,
                                                               "robot": a.device_id}

        # One clinic patient: the one the clinic had first kept, the other merged into it.
        wait_until(lambda: sum(1 for r in clinic_rows(db, pseudonym) if r[2] == "") == 1,
                   "the two merged")
        rows = clinic_rows(db, pseudonym)
        kept = next(r for r in rows if r[2] == "")
        kept_id = {"origin_instance": kept[0], "local_id": kept[1]}
        # The more restrictive of each limit; the side the later registration's (b's).
        assert (kept[3]["plantarflexion"], kept[3]["dorsiflexion"], kept[3]["inversion"]) == \
            (18, 12, 14), kept
        assert kept[4] == "right"
        confirmation = db.rows(
            "SELECT c.changed_by, c.outcome->>'same_person', d.device_id FROM "
            "clinic_patient_changes c JOIN devices d ON d.id = c.device WHERE "
            "c.sample ? 'other'")
        assert confirmation == [["therapist", "merged", b.device_id]], confirmation

        # Every robot: one patient of that pseudonym, the merged limits, no flag, its own name.
        for robot, mine, name in ((a, on_a, "Ada on A"), (b, on_b, "Ada on B")):
            def merged_here():
                found = of_pseudonym(robot, pseudonym)
                return len(found) == 1 and found[0]["rom_limits_deg"]["plantarflexion"] == 18 \
                    and found[0]["rom_limits_deg"]["dorsiflexion"] == 12 \
                    and found[0]["rom_limits_deg"]["inversion"] == 14
            wait_until(merged_here, f"the merged patient on {robot.device_id}")
            here = of_pseudonym(robot, pseudonym)[0]
            assert here["id"] == mine["id"] and here["display_name"] == name, here
            assert here["affected_side"] == "right"
            assert here["clinic"]["possible_duplicates"] == []
            assert here["clinic"]["same_person_confirmed"] is None
        # The record merged into the other points to it; its session is still its patient's.
        gone = a if kept_id == id_b else b
        gone_patient = on_a if gone is a else on_b
        origin, local = robot_db(gone, "SELECT clinic_origin, clinic_local_id FROM patients "
                                       f"WHERE id = {gone_patient['id']}")[0]
        assert {"origin_instance": origin, "local_id": local} == kept_id
        assert robot_db(gone, "SELECT count(*) FROM audit WHERE action = "
                              "'patient.clinic_same_person'") == [(1,)]
        assert b.session(session_b)["patient_id"] == on_b["id"]
        # b's audit has the confirmation.
        confirms = robot_db(b, "SELECT username, detail FROM audit WHERE action LIKE "
                               "'POST %/clinic-duplicate/confirm' AND outcome LIKE '200%'")
        assert len(confirms) == 1 and confirms[0][0] == "therapist", confirms
        assert json.loads(confirms[0][1])["same_person_confirmed"]["clinic_id"] == id_a

        # From now on the merged robot's changes are the kept patient's.
        assert gone.therapist.patch(f"/patients/{gone_patient['id']}",
                                    {"rom_limits_deg": {"eversion": 7}}).status_code == 200
        wait_until(lambda: next(r for r in clinic_rows(db, pseudonym) if r[2] == "")[3]
                   ["eversion"] == 7, "the change on the kept patient")
        other = a if gone is b else b
        wait_until(lambda: of_pseudonym(other, pseudonym)[0]["rom_limits_deg"]["eversion"] == 7,
                   "the lowering on the other robot")
        # No name left either robot.
        dump = "\n".join("\t".join(r) for r in db.rows(
            "SELECT sample::text FROM clinic_patient_changes UNION ALL "
            "SELECT row_to_json(p)::text FROM clinic_patients p"))
        assert "Ada on" not in dump
        assert db.count("conflicts") == 0


def test_a_rename_makes_or_clears_the_flag_at_once(db, tmp_path):
    """A rename's arrival flags or unflags at once (PostgreSQL, the clinic view, both robots), not
    at either patient's next change."""
    with two_robots_apart(db, tmp_path, ("ward-u", "ward-v")) as (domain, (a, b), start):
        # Apart: a registers P-R; b registers another pseudonym and renames its patient to P-R.
        pseudonym = f"P-R-{domain}-{os.getpid()}"
        on_a = a.therapist.post("/patients", {"pseudonym": pseudonym, "display_name": "Ann"})
        assert on_a.status_code == 201, on_a.text
        on_a = on_a.json()
        on_b = b.therapist.post("/patients", {"pseudonym": pseudonym + "-b",
                                              "display_name": "Bea"})
        assert on_b.status_code == 201, on_b.text
        on_b = on_b.json()
        assert b.therapist.patch(f"/patients/{on_b['id']}",
                                 {"pseudonym": pseudonym}).status_code == 200
        id_a = {"origin_instance": a.store_instance(), "local_id": on_a["id"]}
        id_b = {"origin_instance": b.store_instance(), "local_id": on_b["id"]}

        def flagged_in_postgres(name):
            return db.count("clinic_possible_duplicates", f"pseudonym = '{name}'")

        records = start()
        # The rename's arrival flags both.
        wait_until(lambda: flag(a, on_a["id"]) == [{"clinic_id": id_b, "robot": b.device_id}]
                   and flag(b, on_b["id"]) == [{"clinic_id": id_a, "robot": a.device_id}],
                   "both patients flagged once b's rename arrived")
        assert flagged_in_postgres(pseudonym) == 2

        # b renames its patient again, away from a's: neither is flagged any more, at once (a's
        # patient has no change of its own to carry it).
        renamed = pseudonym + "-c"
        assert b.therapist.patch(f"/patients/{on_b['id']}",
                                 {"pseudonym": renamed}).status_code == 200
        wait_until(lambda: flag(a, on_a["id"]) == [] and flag(b, on_b["id"]) == [],
                   "both flags cleared at the rename's arrival", timeout=20)
        assert flagged_in_postgres(pseudonym) == 0 and flagged_in_postgres(renamed) == 0
        listed = view_patients(records)
        assert all(p["possible_duplicates"] == [] for p in listed), listed
        assert of_pseudonym(a, pseudonym)[0]["id"] == on_a["id"]
        # And each robot now has the other's patient too, by its own pseudonym.
        wait_until(lambda: len(of_pseudonym(a, renamed)) == 1 and
                   len(of_pseudonym(b, pseudonym)) == 1, "each robot's patient on the other")
