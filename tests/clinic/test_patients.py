"""Patients across robots (docs/clinic.md, "Patients across robots"), slice by slice:
- A patient's clinic record leaves the robot: each change of the pseudonym, the limits, the side
  or the goals (and none of the name) reaches the records database in the robot's outbox,
  stamped by the clinic's hybrid logical clock, and is merged into the clinic patient its clinic
  id names; every change is kept, with what the merge made of it.
- Records come back to every robot: the records service publishes the merged clinic patients
  (ClinicPatient); another robot shows the patient by pseudonym (no name) with their limits and
  side; a lowering of the limits applies there at once, a raise is held until a therapist there
  confirms it (REST, audited); that robot's audit shows both."""
import json
import os
import sqlite3

from conftest import Records, robot, wait_until


def changes_of(db, pseudonym):
    """Every change of the clinic patient now called `pseudonym`, oldest first by stamp."""
    return [(json.loads(r[0]), json.loads(r[1])) for r in db.rows(
        "SELECT c.sample, c.outcome FROM clinic_patient_changes c JOIN clinic_patients p ON "
        f"p.id = c.clinic_patient WHERE p.pseudonym = '{pseudonym}' "
        "ORDER BY c.hlc_physical_ms, c.hlc_counter, c.hlc_instance")]


def test_a_patients_changes_reach_the_clinic_record_without_the_name(clinic, db):
    a = robot(clinic, "ward-p")
    name = f"Ada Lovelace {os.getpid()}"
    t = a.therapist
    r = t.post("/patients", {"pseudonym": f"P-move-{clinic['domain']}", "display_name": name,
                             "affected_side": "left",
                             "rom_limits_deg": {"plantarflexion": 25, "dorsiflexion": 15}})
    assert r.status_code == 201, r.text
    p = r.json()
    pseudonym = p["pseudonym"]
    # The name alone changes nothing the clinic keeps.
    assert t.patch(f"/patients/{p['id']}", {"display_name": name + " B."}).status_code == 200
    assert t.patch(f"/patients/{p['id']}", {"rom_limits_deg": {"plantarflexion": 18}}).status_code \
        == 200
    assert t.patch(f"/patients/{p['id']}", {"affected_side": "right"}).status_code == 200
    goal = t.post(f"/patients/{p['id']}/goals", {"direction": "dorsiflexion", "target_deg": 18,
                                                 "side": "right", "due_date": "2027-03-01"})
    assert goal.status_code == 201, goal.text

    wait_until(lambda: len(changes_of(db, pseudonym)) == 4, "the four changes in PostgreSQL")
    wait_until(lambda: a.outbox_size() == 0, "the changes acknowledged")
    instance = a.store_instance()
    row = db.rows("SELECT origin_instance, local_id, affected_side, rom_limits_deg, "
                  f"force_limit_n, goals FROM clinic_patients WHERE pseudonym = '{pseudonym}'")
    assert len(row) == 1, row
    origin, local_id, side, rom, force, goals = row[0]
    assert (origin, int(local_id), side) == (instance, p["id"], "right")
    rom = json.loads(rom)
    assert rom["plantarflexion"] == 18 and rom["dorsiflexion"] == 15
    assert float(force) == t.get(f"/patients/{p['id']}").json()["force_limit_n"]
    assert [(g["direction"], g["target_deg"]) for g in json.loads(goals)] == [("dorsiflexion", 18)]

    changes = changes_of(db, pseudonym)
    assert [c["changed"] for c, _ in changes] == [
        ["pseudonym", "affected_side", "goals", "limits"], ["limits"], ["affected_side"],
        ["goals"]]
    # Each stamped by this robot's clock, the limits' change naming the creation's as replaced,
    # and applied as made (one robot, nothing apart).
    assert all(c["hlc"]["instance"] == instance for c, _ in changes)
    assert changes[1][0]["limits_base_hlc"] == changes[0][0]["hlc"]
    assert changes[1][1]["limits"] == "applied"
    assert changes[1][0]["changed_by"] == "therapist"
    # No name left the robot: not in any change, not in the clinic patient.
    dump = "\n".join("\t".join(r) for r in db.rows(
        "SELECT sample::text FROM clinic_patient_changes UNION ALL "
        "SELECT row_to_json(p)::text FROM clinic_patients p"))
    assert "Lovelace" not in dump and pseudonym in dump
    assert db.count("conflicts") == 0

    # A restarted service receives nothing again: every change was acknowledged once.
    stats = clinic["records"].stop()
    assert stats["rejected"] == 0, clinic["records"].stderr()
    clinic["records"] = Records(db, clinic["domain"])
    assert len(changes_of(db, pseudonym)) == 4


def robot_db(robot, sql):
    db = sqlite3.connect(os.path.join(robot.server.data_dir, "ankled.db"), timeout=10)
    try:
        return db.execute(sql).fetchall()
    finally:
        db.close()


def by_pseudonym(robot, pseudonym):
    found = [p for p in robot.therapist.get("/patients").json() if p["pseudonym"] == pseudonym]
    return found[0] if found else None


def test_a_patient_registered_on_one_robot_comes_to_another_lowerings_at_once_raises_confirmed(
        clinic, db):
    a, b = robot(clinic, "ward-q"), robot(clinic, "ward-r")
    name = f"Grace Hopper {os.getpid()}"
    r = a.therapist.post("/patients", {"pseudonym": f"P-travel-{clinic['domain']}",
                                       "display_name": name, "affected_side": "right",
                                       "rom_limits_deg": {"plantarflexion": 20,
                                                          "dorsiflexion": 12}})
    assert r.status_code == 201, r.text
    on_a = r.json()
    pseudonym = on_a["pseudonym"]

    # On robot b by pseudonym, no name, with a's limits and side.
    wait_until(lambda: by_pseudonym(b, pseudonym) is not None, "the patient on robot b")
    on_b = by_pseudonym(b, pseudonym)
    assert on_b["display_name"] == "" and name not in json.dumps(on_b)
    assert on_b["affected_side"] == "right"
    assert on_b["rom_limits_deg"] == on_a["rom_limits_deg"]
    assert on_b["force_limit_n"] == on_a["force_limit_n"]

    # A lowering on a applies on b at once.
    assert a.therapist.patch(f"/patients/{on_a['id']}",
                             {"rom_limits_deg": {"plantarflexion": 15}}).status_code == 200
    wait_until(lambda: b.therapist.get(f"/patients/{on_b['id']}").json()["rom_limits_deg"]
               ["plantarflexion"] == 15, "the lowering applied on b")
    assert b.therapist.get(f"/patients/{on_b['id']}/clinic-raise").status_code == 404
    # A raise on a (confirmed there) is held on b for its therapist.
    assert a.therapist.patch(f"/patients/{on_a['id']}", {"rom_limits_deg": {"plantarflexion": 22},
                                                         "confirm_raise": True}).status_code == 200
    wait_until(lambda: b.therapist.get(f"/patients/{on_b['id']}/clinic-raise").status_code == 200,
               "the raise held on b")
    held = b.therapist.get(f"/patients/{on_b['id']}/clinic-raise").json()
    assert held["raised"] == ["plantarflexion"] and held["rom_limits_deg"]["plantarflexion"] == 22
    assert b.therapist.get(f"/patients/{on_b['id']}").json()["rom_limits_deg"]["plantarflexion"] \
        == 15
    # An observer may not confirm it; the therapist does, audited.
    observer = b.server.login("observer")
    assert observer.post(f"/patients/{on_b['id']}/clinic-raise/confirm").status_code == 403
    r = b.therapist.post(f"/patients/{on_b['id']}/clinic-raise/confirm")
    assert r.status_code == 200, r.text
    assert r.json()["rom_limits_deg"]["plantarflexion"] == 22
    assert b.therapist.get(f"/patients/{on_b['id']}/clinic-raise").status_code == 404
    assert b.therapist.post(f"/patients/{on_b['id']}/clinic-raise/confirm").status_code == 404

    # b's history and audit show both changes: the lowering by the clinic, the raise confirmed.
    history = b.therapist.get(f"/patients/{on_b['id']}/limit-history").json()
    clinic_entries = [(h["username"], h["rom_limits_deg"]["plantarflexion"], h["raised"])
                      for h in reversed(history) if h["source"] == "clinic"]
    assert clinic_entries == [("clinic", 20, []), ("clinic", 15, []),
                              ("therapist", 22, ["plantarflexion"])], history
    imports = robot_db(b, "SELECT detail FROM audit WHERE action = 'patient.clinic_import' AND "
                          f"target = 'patient/{on_b['id']}' ORDER BY id")
    details = [json.loads(d[0]) for d in imports]
    assert any(d.get("lowered") == ["plantarflexion"] for d in details), details
    assert any(d.get("raise_pending") == ["plantarflexion"] for d in details), details
    confirms = robot_db(b, "SELECT username, target, detail FROM audit WHERE action LIKE "
                           "'POST %/patients/{id}/clinic-raise/confirm' AND outcome LIKE '200%'")
    assert [(u, t) for u, t, _ in confirms] == [("therapist", str(on_b["id"]))], confirms
    assert json.loads(confirms[0][2])["clinic_raise_confirmed"]["raised"] == ["plantarflexion"]
    # Nothing b imported or confirmed went back out as a change of b's: only a's are there.
    wait_until(lambda: b.outbox_size() == 0 and a.outbox_size() == 0, "the outboxes emptied")
    devices = db.rows("SELECT DISTINCT d.device_id FROM clinic_patient_changes c JOIN devices d "
                      "ON d.id = c.device JOIN clinic_patients p ON p.id = c.clinic_patient "
                      f"WHERE p.pseudonym = '{pseudonym}'")
    assert devices == [[a.device_id]], devices
