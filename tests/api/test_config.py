"""ankled's configuration and accounts from the command line: the default config parses and
round-trips, bad files are refused naming file, position and key, and the first start says
how to create an admin."""
import os
import subprocess
import time
import tomllib

from conftest import ANKLED, Server


def run(*args, input_=None):
    return subprocess.run([ANKLED, *args], capture_output=True, text=True, input=input_, timeout=30)


def test_the_default_config_is_valid_toml_and_accepted(tmp_path):
    r = run("--print-default-config")
    assert r.returncode == 0
    doc = tomllib.loads(r.stdout)
    assert doc["server"]["listen"] == "127.0.0.1:8080"
    assert doc["safety"]["force_n"] == 300.0 and doc["device"]["rate_hz"] == 500
    cfg = tmp_path / "ankled.toml"
    cfg.write_text(r.stdout.replace('listen = "127.0.0.1:8080"', 'listen = "127.0.0.1:0"'))
    s = Server(data_dir=str(tmp_path), extra=["--config", str(cfg)])
    s.start()  # port 0 from the file is overridden by the test's --listen
    s.stop()


def test_bad_config_files_name_file_line_and_key(tmp_path):
    cases = {
        "[server]\nbogus = 1\n": "server.bogus: unknown key",
        "[device]\nrate_hz = 5000\n": "device.rate_hz: must lie in 100..1000",
        "[device]\nmaster_heartbeat_consumer_ms = 50\n": "device.master_heartbeat_consumer_ms: must lie in 100..2000",
        "[safety]\nfeedback_timeout_ms = 0\n": "safety.feedback_timeout_ms: must lie in 1..1000",
        "[safety]\nforce_missing_ms = 2000\n": "safety.force_missing_ms: must lie in 0..1000",
        "[safety]\nstuck_effort_n = 2\n": "safety.stuck_effort_n: must lie in 5..1000",
        "[safety]\nforce_n = \"heavy\"\n": "safety.force_n: expected a number",
        "[server\n": "",
    }
    for text, message in cases.items():
        cfg = tmp_path / "bad.toml"
        cfg.write_text(text)
        r = run("--config", str(cfg), "--data-dir", str(tmp_path))
        assert r.returncode == 2, (text, r.stderr)
        assert str(cfg) + ":" in r.stderr and message in r.stderr, r.stderr


def test_first_start_says_how_to_add_an_admin_and_user_add_checks_input(tmp_path):
    s = Server(data_dir=str(tmp_path))
    s.start()
    s.stop()
    log = open(os.path.join(str(tmp_path), "ankled.log")).read()
    assert "no users yet" in log and "--role admin --password-stdin" in log
    r = run("user", "add", "x", "--role", "king", "--password-stdin", "--data-dir", str(tmp_path), input_="12345678\n")
    assert r.returncode != 0 and "--role" in r.stderr
    r = run("user", "add", "x", "--role", "admin", "--password-stdin", "--data-dir", str(tmp_path), input_="short\n")
    assert r.returncode != 0 and "at least 8" in r.stderr
    r = run("user", "add", "x", "--role", "admin", "--password-stdin", "--data-dir", str(tmp_path), input_="long-enough\n")
    assert r.returncode == 0
    r = run("user", "add", "x", "--role", "admin", "--password-stdin", "--data-dir", str(tmp_path), input_="long-enough\n")
    assert r.returncode != 0 and "exists" in r.stderr


def test_the_connection_limit_answers_503_and_recovers(tmp_path):
    # Waiting sockets are closed for room (test_estop_lane.py); WebSockets are not: with both
    # general slots held by them, a request in the reserve is a 503 unless it is the e-stop
    # or /health.
    import requests
    from conftest import connect
    cfg = tmp_path / "limit.toml"
    cfg.write_text("[server]\nmax_connections = 2\nreserved_connections = 1\n")
    s = Server(data_dir=str(tmp_path), extra=["--config", str(cfg)])
    s.add_users()
    s.start()
    try:
        admin = s.login("admin")
        held = [connect(s, admin) for _ in range(2)]
        admin.s.close()  # its idle keep-alive connection: closed for room anyway
        time.sleep(0.3)
        r = requests.get(s.base + "/device", headers={"Authorization": f"Bearer {admin.token}"},
                         timeout=5)
        assert r.status_code == 503 and r.headers["Retry-After"] == "1"
        assert r.json()["error"]["code"] == "too_many_connections"
        assert requests.get(s.base + "/health", timeout=5).status_code == 200
        for ws in held:
            ws.close()
        deadline = time.time() + 10
        while admin.get("/device").status_code != 200:
            assert time.time() < deadline, "the server never recovered from the limit"
            time.sleep(0.1)
        metrics = admin.get("/metrics").text
        refused = [line for line in metrics.splitlines()
                   if line.startswith("ankled_http_connections_refused_total ")]
        assert refused and int(refused[0].split()[1]) >= 1, refused
    finally:
        s.stop()
