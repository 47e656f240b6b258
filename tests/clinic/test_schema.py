"""The records database's schema (docs/clinic.md): versioned migrations in schema_migrations,
applied once (also by two services started at once), a database newer than the program refused
with words, and the tables the clinic's record needs."""
import subprocess
import threading

from conftest import RECORDS


def migrate(db):
    return subprocess.run([RECORDS, "--database", db.conninfo, "--migrate-only"],
                          capture_output=True, text=True, timeout=60)




def test_a_fresh_database_gets_every_migration_once(db):
    r = migrate(db)
    assert r.returncode == 0, r.stderr
    assert "(was 0)" in r.stdout
    versions = [int(v) for (v,) in db.rows("SELECT version FROM schema_migrations ORDER BY 1")]
    assert versions == list(range(1, len(versions) + 1)) and versions
    tables = {t for (t,) in db.rows(
        "SELECT tablename FROM pg_tables WHERE schemaname = 'public'")}
    assert {"devices", "device_states", "sessions", "repetition_reports", "session_summaries",
            "assessments", "safety_events", "conflicts", "schema_migrations"} <= tables
    # Every time is a timestamptz; the patient is a pseudonym, never a name.
    types = dict((f"{t}.{c}", ty) for t, c, ty in db.rows(
        "SELECT table_name, column_name, data_type FROM information_schema.columns "
        "WHERE table_schema = 'public'"))
    for column in ("session_summaries.started_at", "session_summaries.ended_at",
                   "repetition_reports.ended_at", "safety_events.stamp", "device_states.stamp",
                   "devices.started_at"):
        assert types[column] == "timestamp with time zone", column
    assert types["devices.store_instance"] == "uuid"
    assert not [c for c in types if "name" in c.split(".")[1] and "pseudonym" not in c]

    again = migrate(db)
    assert again.returncode == 0 and f"(was {len(versions)})" in again.stdout
    assert db.count("schema_migrations") == len(versions)


def test_two_services_migrating_at_once_migrate_once(db):
    results = []
    threads = [threading.Thread(target=lambda: results.append(migrate(db))) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(r.returncode == 0 for r in results), [r.stderr for r in results]
    assert sorted(r.stdout.split("(was ")[1][0] != "0" for r in results) == [False, True, True]
    assert db.count("schema_migrations") == int(db.value("SELECT max(version) FROM "
                                                         "schema_migrations"))


def test_a_database_newer_than_the_program_is_refused_with_words(db):
    assert migrate(db).returncode == 0
    newest = int(db.value("SELECT max(version) FROM schema_migrations"))
    db.rows(f"INSERT INTO schema_migrations(version) VALUES ({newest + 1}) RETURNING version")
    r = migrate(db)
    assert r.returncode == 3, r.stdout + r.stderr
    assert f"schema version {newest + 1}, newer than this ankle-records ({newest})" in r.stderr
    # The service refuses the same way, before it joins DDS.
    s = subprocess.run([RECORDS, "--database", db.conninfo], capture_output=True, text=True,
                       timeout=60)
    assert s.returncode == 3 and "newer than this ankle-records" in s.stderr


def test_an_unreachable_database_is_named(tmp_path):
    r = subprocess.run([RECORDS, "--database", f"host={tmp_path} dbname=nothing",
                        "--migrate-only"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert "cannot connect to the records database" in r.stderr


def test_the_configuration_file_is_read_and_unknown_keys_refused(db, tmp_path):
    cfg = tmp_path / "records.toml"
    cfg.write_text(f'[database]\nconnection = "{db.conninfo}"\n[dds]\ndomain_id = 7\n')
    r = subprocess.run([RECORDS, "--config", str(cfg), "--migrate-only"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert db.count("schema_migrations") >= 1
    cfg.write_text('[dds]\ndomain = 7\n')
    r = subprocess.run([RECORDS, "--config", str(cfg), "--migrate-only"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and f"{cfg}:2:10: dds.domain: unknown key" in r.stderr, r.stderr
    cfg.write_text(f'[database]\nconnection = "{db.conninfo}"\n[service]\noffline_after_s = 2.5\n')
    r = subprocess.run([RECORDS, "--config", str(cfg), "--migrate-only"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    cfg.write_text('[service]\noffline_after_s = 0.5\n')
    r = subprocess.run([RECORDS, "--config", str(cfg), "--migrate-only"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and \
        f"{cfg}:2:19: service.offline_after_s: must lie in 1..3600" in r.stderr, r.stderr
