"""DDS (docs/dds.md): a real ankled and real ankle-dds-logger processes on the loopback
profile, inside the private network namespace the suite runs in. Each test uses a domain of
its own, so that no other test's daemon shows up in its logs."""
import itertools
import json
import os
import pwd
import shlex
import signal
import subprocess
import time

import pytest

from conftest import ANKLED, SHORT_PLAN, Server, new_patient

LOGGER = os.path.join(os.path.dirname(ANKLED), "ankle-dds-logger")
# Each ctest test has a network namespace of its own, so domains only need to differ within one
# pytest run. They stay at or below 100: RTPS ports are 7400 + 250 * domain + ..., and a domain
# above 101 puts them in the kernel's ephemeral range (32768 and up), where any other socket of
# the test (an HTTP client, a participant's own send socket) may take the port a participant
# must listen on and push it outside the ids its peers probe: a participant nobody discovers.
_domains = itertools.cycle(range(1 + os.getpid() % 40, 101))


def next_domain():
    """A DDS domain id of this run's own whose RTPS ports lie below the ephemeral range."""
    return next(_domains)


class Logger:
    """An ankle-dds-logger process (or another subscriber that writes the same JSON lines, as
    tests/interop's Cyclone DDS one does) writing to a file; lines() reads what it has so far."""

    def __init__(self, domain, path, *extra, binary=LOGGER, env=None):
        self.path = path
        self.proc = subprocess.Popen([binary, "--domain", str(domain), "--out", str(path), *extra],
                                     stderr=subprocess.PIPE, text=True, env=env)
        # A participant may report on others (a refused handshake, say) before it says it listens.
        self.early = []
        for _ in range(50):
            line = self.proc.stderr.readline()
            if "listening on domain" in line or not line:
                break
            self.early.append(line)
        assert "listening on domain" in line, "".join(self.early) + line

    def lines(self):
        if not os.path.exists(self.path):
            return []
        with open(self.path) as f:
            # The subscriber may be writing the last line as we read: only whole lines count.
            return [json.loads(line) for line in f if line.endswith("\n") and line.strip()]

    def samples(self, topic):
        return [d["sample"] for d in self.lines() if d["topic"] == topic and "sample" in d]

    def wait_for(self, predicate, what, timeout=20):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if predicate(self):
                return
            time.sleep(0.05)
        raise AssertionError(f"the logger never saw {what}; it has {len(self.lines())} lines; "
                             f"exit status {self.proc.poll()}; stderr: {self.stderr_so_far()!r}")

    def stderr_so_far(self):
        """What the subscriber wrote on stderr since it said it listens, without waiting."""
        if self.proc.stderr.closed:
            return getattr(self, "stderr", "")
        fd, chunks = self.proc.stderr.fileno(), []
        os.set_blocking(fd, False)
        try:
            while chunk := os.read(fd, 65536):
                chunks.append(chunk)
        except BlockingIOError:
            pass
        finally:
            os.set_blocking(fd, True)
        return b"".join(chunks).decode(errors="replace")[-4000:]

    def stop(self, sig=signal.SIGTERM):
        """Ends the process; `stderr` is then what it wrote there after it said it listens."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(timeout=10)
        if not self.proc.stderr.closed:
            self.stderr = self.proc.stderr.read()
            self.proc.stderr.close()


def unstarted_dds_server(tmp_path):
    """An ankled with users, on a domain of its own (`.domain`, `.device_id`), not started."""
    domain = next_domain()
    cfg = tmp_path / "dds.toml"
    cfg.write_text(f'[device]\nid = "robot-{domain}"\n[dds]\ndomain_id = {domain}\n')
    s = Server(data_dir=str(tmp_path / "data"), extra=["--config", str(cfg)])
    os.makedirs(s.data_dir, exist_ok=True)
    s.add_users()
    s.domain = domain
    s.device_id = f"robot-{domain}"
    return s


@pytest.fixture
def dds_server(tmp_path):
    s = unstarted_dds_server(tmp_path)
    s.start()
    yield s
    s.stop()


def run_session(therapist, plan, wait_states=("completed",)):
    therapist.make_ready()
    patient = new_patient(therapist)
    r = therapist.post("/sessions", {"patient_id": patient["id"], "plan": plan})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert therapist.post(f"/sessions/{sid}/start").status_code == 200
    return patient, sid


SUMMARY_FIELDS = {"device_id", "session_id", "patient_pseudonym", "outcome", "profile", "motion",
                  "amplitude_deg", "amplitude_neg_deg", "omega_max_deg_s", "cycles_planned",
                  "repetitions", "duration_s", "rom_positive_deg", "rom_negative_deg",
                  "peak_force_n", "mean_constant_speed_fraction", "mean_sparc", "fluctuations",
                  "max_tracking_error_mm", "safety_events", "started_unix_s", "ended_unix_s",
                  "started_by", "ramp_s", "hold_s", "warmup_cycles", "planned_duration_s"}


def check_progress_query(log_path, pseudonym, summary):
    """docs/dds.md's progress query, run as written there on a real logger's file."""
    with open(os.path.join(os.path.dirname(__file__), "..", "..", "docs", "dds.md")) as f:
        section = f.read().split("### A patient's progress over weeks", 1)[1]
    block = section.split("```sh\n", 1)[1].split("\n```", 1)[0]
    first, rest = block.split("\n", 1)
    assert first.startswith("LOG=") and "PATIENT=" in first
    script = f"LOG={shlex.quote(str(log_path))} PATIENT={shlex.quote(pseudonym)}\n" + rest
    r = subprocess.run(["bash", "-euo", "pipefail", "-c", script], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2, lines  # one session, then one week
    when = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(int(summary["started_unix_s"])))
    assert lines[0].startswith(f'"{when}","therapist","plantarflexion_dorsiflexion",5,"completed",3,')
    week = time.strftime("%G-W%V", time.gmtime(summary["ended_unix_s"]))
    assert lines[1].startswith(f'"{week}",3,')


def test_a_session_reaches_the_logger_complete_and_in_order(dds_server, tmp_path):
    log = Logger(dds_server.domain, tmp_path / "log.jsonl")
    try:
        log.wait_for(lambda l: l.samples("ankle_rehab_DeviceIdentity"), "the device identity")
        identity = log.samples("ankle_rehab_DeviceIdentity")[0]
        assert identity["device_id"] == dds_server.device_id and identity["mode"] == "simulated"
        therapist = dds_server.login("therapist")
        patient, sid = run_session(therapist, dict(SHORT_PLAN, cycles=3))
        session = therapist.wait_session(sid, ("completed",), timeout=60)
        log.wait_for(lambda l: l.samples("ankle_rehab_SessionSummary"), "the session summary")

        states = [s for s in log.samples("ankle_rehab_SessionState") if s["session_id"] == sid]
        assert [s["state"] for s in states][0] == "running"
        assert states[-1]["state"] == "completed" and states[-1]["cycle"] == 3
        assert all(s["patient_pseudonym"] == patient["pseudonym"] for s in states)
        stamps = [s["stamp_unix_s"] for s in states]
        assert stamps == sorted(stamps)

        reports = [r for r in log.samples("ankle_rehab_RepetitionReport") if r["session_id"] == sid]
        assert [r["index"] for r in reports] == [0, 1, 2]
        for dds_rep, rest_rep in zip(reports, session["repetitions"]):
            assert dds_rep["rom_positive_deg"] == pytest.approx(rest_rep["rom_positive_deg"])
            assert dds_rep["peak_force_n"] == pytest.approx(rest_rep["peak_force_n"])
            assert dds_rep["sparc"] == pytest.approx(rest_rep["sparc"])
            assert dds_rep["duration_s"] > 0

        summary = log.samples("ankle_rehab_SessionSummary")[-1]
        assert set(summary) == SUMMARY_FIELDS
        assert summary["session_id"] == sid and summary["outcome"] == "completed"
        assert summary["repetitions"] == 3 and summary["cycles_planned"] == 3
        assert summary["patient_pseudonym"] == patient["pseudonym"]
        assert summary["rom_positive_deg"] == pytest.approx(
            max(r["rom_positive_deg"] for r in session["repetitions"]))
        assert summary["safety_events"] == 0
        # When and by whom, as REST stored it: a logger that joins late can tell.
        assert summary["started_by"] == "therapist" == session["started_by"]
        assert summary["started_unix_s"] == pytest.approx(session["started_at"], abs=1e-6)
        assert summary["ended_unix_s"] == pytest.approx(session["ended_at"], abs=1e-6)
        assert summary["started_unix_s"] < summary["ended_unix_s"] <= time.time()
        assert summary["ramp_s"] == SHORT_PLAN["ramp_s"] and summary["warmup_cycles"] == 0
        assert summary["planned_duration_s"] > 0
        for dds_rep, rest_rep in zip(reports, session["repetitions"]):
            assert dds_rep["ended_unix_s"] == pytest.approx(rest_rep["ended_unix_s"], abs=1e-6)
            assert dds_rep["session_started_unix_s"] == summary["started_unix_s"]
            assert dds_rep["started_by"] == "therapist"
            assert dds_rep["amplitude_deg"] == pytest.approx(SHORT_PLAN["amplitude_deg"])
        ends = [r["ended_unix_s"] for r in reports]
        assert summary["started_unix_s"] < ends[0] < ends[1] < ends[2] <= summary["ended_unix_s"]
        check_progress_query(log.path, patient["pseudonym"], summary)

        batches = log.samples("ankle_rehab_Telemetry")
        assert batches and all(1 <= len(b["samples"]) <= 64 for b in batches)
        running = [b for b in batches if b["session_id"] == sid and b["state"] == "running"]
        assert running, "no telemetry batch of the running session"
        assert len(running[0]["samples"][0]["force_n"]) == 3
        assert [b["batch_seq"] for b in batches] == sorted(b["batch_seq"] for b in batches)

        log.wait_for(lambda l: len(l.samples("ankle_rehab_Heartbeat")) >= 2, "two heartbeats")
        beats = log.samples("ankle_rehab_Heartbeat")
        assert beats[-1]["seq"] > beats[0]["seq"] and beats[-1]["loop_live"]
        assert {d["state"] for d in log.samples("ankle_rehab_DeviceState")} >= {"running", "completed"}
    finally:
        log.stop()


STRENGTH_FIELDS = {"device_id", "session_id", "patient_pseudonym", "outcome", "end_reason", "mode",
                   "motion", "side", "results", "best_peak_positive_nm", "best_peak_negative_nm",
                   "work_positive_j", "work_negative_j", "agonist_antagonist_ratio",
                   "started_unix_s", "ended_unix_s", "started_by"}


def test_an_active_session_reaches_the_logger_as_a_strength_report(dds_server, tmp_path):
    log = Logger(dds_server.domain, tmp_path / "strength.jsonl",
                 "--topics", "ankle_rehab_StrengthReport")
    try:
        therapist = dds_server.login("therapist")
        therapist.make_ready()
        patient = new_patient(therapist)
        r = therapist.post("/sessions", {"patient_id": patient["id"], "active": {
            "mode": "isokinetic", "side": "right", "speed_deg_s": 20.0, "positive_deg": 8.0,
            "negative_deg": 8.0, "repetitions": 1, "rest_s": 0.2, "negative_stroke": "eccentric"}})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        assert therapist.post(f"/sessions/{sid}/start").status_code == 200
        session = therapist.wait_session(sid, ("completed", "stopped", "aborted"), timeout=90)
        assert session["state"] == "completed", session["end_reason"]
        log.wait_for(lambda l: any(m["session_id"] == sid
                                   for m in l.samples("ankle_rehab_StrengthReport")),
                     "the strength report")
        [m] = [m for m in log.samples("ankle_rehab_StrengthReport") if m["session_id"] == sid]
        assert set(m) == STRENGTH_FIELDS
        assert m["device_id"] == dds_server.device_id
        assert m["patient_pseudonym"] == patient["pseudonym"] and m["started_by"] == "therapist"
        assert (m["outcome"], m["end_reason"], m["mode"], m["side"]) == (
            "completed", "completed", "isokinetic", "right")
        assert m["motion"] == "plantarflexion_dorsiflexion"
        assert m["started_unix_s"] == pytest.approx(session["started_at"], abs=1e-6)
        assert m["ended_unix_s"] == pytest.approx(session["ended_at"], abs=1e-6)
        rest = session["active_results"]
        assert [(x["direction"], x["contraction"]) for x in m["results"]] == [
            ("plantarflexion", "concentric"), ("dorsiflexion", "eccentric")]
        for dds_result, rest_result in zip(m["results"], rest):
            # The store keeps the results rounded to 0.01; DDS has the loop's numbers.
            for key in ("peak_nm", "mean_nm", "duration_s", "work_j", "mean_power_w",
                        "mean_speed_deg_s"):
                assert dds_result[key] == pytest.approx(rest_result[key], abs=0.006), key
            assert dds_result["angle_deg"] == pytest.approx(rest_result["peak_angle_deg"], abs=0.006)
            assert dds_result["time_to_peak_s"] is None, "NaN: not an isokinetic measure"
        summary = session["active_summary"]
        assert m["work_positive_j"] == pytest.approx(summary["positive"]["work_j"], abs=0.006)
        assert m["best_peak_negative_nm"] == pytest.approx(summary["negative"]["best_peak_nm"],
                                                           abs=0.006)
        # A relaxed simulated patient: no ratio of noise, on DDS (NaN) as on REST (null).
        assert m["agonist_antagonist_ratio"] is None and summary["agonist_antagonist_ratio"] is None
    finally:
        log.stop()


def test_a_late_joiner_gets_the_last_session_state_and_summary(dds_server, tmp_path):
    therapist = dds_server.login("therapist")
    patient, sid = run_session(therapist, SHORT_PLAN)
    therapist.wait_session(sid, ("completed",), timeout=60)
    time.sleep(0.5)  # the hub and the publisher have passed the end on
    late = Logger(dds_server.domain, tmp_path / "late.jsonl")
    try:
        late.wait_for(lambda l: l.samples("ankle_rehab_SessionSummary"), "the summary")
        late.wait_for(lambda l: l.samples("ankle_rehab_SessionState"), "the session state")
        assert late.samples("ankle_rehab_SessionSummary")[-1]["session_id"] == sid
        state = [s for s in late.samples("ankle_rehab_SessionState") if s["session_id"] == sid]
        assert state[-1]["state"] == "completed"
        late.wait_for(lambda l: l.samples("ankle_rehab_DeviceState"), "the device state")
        assert late.samples("ankle_rehab_DeviceState")[-1]["state"] == "completed"
        assert [r["index"] for r in late.samples("ankle_rehab_RepetitionReport")
                if r["session_id"] == sid] == [0]
    finally:
        late.stop()


def test_killing_the_subscriber_mid_session_does_not_disturb_it(dds_server, tmp_path):
    therapist = dds_server.login("therapist")
    admin = dds_server.login("admin")
    log = Logger(dds_server.domain, tmp_path / "killed.jsonl")
    patient, sid = run_session(therapist, dict(SHORT_PLAN, cycles=3))
    # Keep-alives while waiting: the dead-man pauses a session that hears nothing for 2 s.
    log.wait_for(lambda l: therapist.keepalive() and l.samples("ankle_rehab_RepetitionReport"),
                 "a first report", timeout=60)
    log.stop(signal.SIGKILL)
    session = therapist.wait_session(sid, ("completed", "aborted", "stopped"), timeout=60)
    assert session["state"] == "completed"
    assert len(session["repetitions"]) == 3 and session["events"] == []
    metrics = admin.get("/metrics").text
    values = {line.split()[0]: float(line.split()[1]) for line in metrics.splitlines()
              if line and not line.startswith("#")}
    assert values["ankled_dds_dropped_total"] == 0
    assert values["ankled_dds_samples_written_total"] > 0
    assert values["ankled_dds_outbox_errors_total"] == 0


def test_safety_events_and_the_latched_state_arrive(dds_server, tmp_path):
    therapist = dds_server.login("therapist")
    log = Logger(dds_server.domain, tmp_path / "safety.jsonl",
                 "--topics", "ankle_rehab_SafetyEvent,ankle_rehab_DeviceState")
    try:
        patient, sid = run_session(therapist, dict(SHORT_PLAN, cycles=3))
        therapist.wait_session(sid, ("running",))
        time.sleep(0.5)
        assert therapist.post("/device/estop").status_code == 200
        therapist.wait_session(sid, ("aborted",))
        log.wait_for(lambda l: any(e["kind"] == "estop" for e in l.samples("ankle_rehab_SafetyEvent")),
                     "the e-stop event")
        event = [e for e in log.samples("ankle_rehab_SafetyEvent") if e["kind"] == "estop"][-1]
        assert event["session_id"] == sid and event["action"] == "quick_stop"
        assert event["device_id"] == dds_server.device_id
        log.wait_for(lambda l: any(d["latched"] and "estop" in d["faults"]
                                   for d in l.samples("ankle_rehab_DeviceState")), "the latch")
        assert {d["topic"] for d in log.lines()} <= {"ankle_rehab_SafetyEvent",
                                                     "ankle_rehab_DeviceState"}
    finally:
        log.stop()


def test_ankled_started_after_many_local_subscribers_reaches_each_of_them(tmp_path):
    # Fast DDS gives each participant on a host the next free participant id, and on loopback
    # a participant finds others only by probing the ids of its initial peer list (4 by
    # default). Started (or restarted) after five local subscribers, ankled has id 5: the
    # fifth subscriber (id 4) and ankled would never probe each other.
    server = unstarted_dds_server(tmp_path)
    loggers = [Logger(server.domain, tmp_path / f"log{i}.jsonl") for i in range(6)]
    try:
        server.start()
        for i, log in enumerate(loggers):
            log.wait_for(lambda l: l.samples("ankle_rehab_DeviceIdentity"),
                         f"the device identity (subscriber {i})", timeout=30)
            assert log.samples("ankle_rehab_DeviceIdentity")[-1]["device_id"] == server.device_id
    finally:
        server.stop()
        for log in loggers:
            log.stop()


def test_ankled_run_publishes_the_same_topics(tmp_path):
    domain = next_domain()
    log = Logger(domain, tmp_path / "run.jsonl")
    try:
        r = subprocess.run([ANKLED, "run", "--preset", "paper", "--cycles", "2", "--fast",
                            "--dds-domain", str(domain), "--patient", "P-RUN", "--device-id",
                            "bench-robot"], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        log.wait_for(lambda l: l.samples("ankle_rehab_SessionSummary"), "the summary")
        summary = log.samples("ankle_rehab_SessionSummary")[-1]
        assert set(summary) == SUMMARY_FIELDS
        assert summary["outcome"] == "completed" and summary["repetitions"] == 2
        assert summary["patient_pseudonym"] == "P-RUN" and summary["device_id"] == "bench-robot"
        assert summary["started_by"] == pwd.getpwuid(os.geteuid()).pw_name
        assert 0 < summary["started_unix_s"] < summary["ended_unix_s"] <= time.time()
        run_summary = json.loads(r.stdout)
        reports = log.samples("ankle_rehab_RepetitionReport")
        assert [x["index"] for x in reports] == [0, 1]
        assert reports[1]["constant_speed_fraction"] == pytest.approx(
            run_summary["repetitions"][1]["constant_speed_fraction"])
        assert [s["state"] for s in log.samples("ankle_rehab_SessionState")][-1] == "completed"
    finally:
        log.stop()


def test_the_logger_takes_the_former_dotted_topic_names(tmp_path):
    r = subprocess.run([LOGGER, "--topics", "ankle_rehab.SessionSummary,ankle_rehab_Heartbeat",
                        "--seconds", "1"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "'ankle_rehab.SessionSummary' is now named 'ankle_rehab_SessionSummary'" in r.stderr


def test_the_logger_refuses_unknown_topics_and_profiles(tmp_path):
    r = subprocess.run([LOGGER, "--topics", "ankle_rehab_Nothing", "--seconds", "1"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "ankle_rehab_Nothing" in r.stderr
    r = subprocess.run([LOGGER, "--profile", str(tmp_path / "none.xml"), "--seconds", "1"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "none.xml" in r.stderr
    r = subprocess.run([LOGGER, "--participant-profile", "bogus", "--seconds", "1"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "bogus" in r.stderr


def test_dds_can_be_turned_off(tmp_path):
    domain = next_domain()
    cfg = tmp_path / "off.toml"
    cfg.write_text(f"[dds]\nenabled = false\ndomain_id = {domain}\n")
    log = Logger(domain, tmp_path / "off.jsonl")
    s = Server(data_dir=str(tmp_path / "data"), extra=["--config", str(cfg)])
    os.makedirs(s.data_dir, exist_ok=True)
    s.add_users()
    s.start()
    try:
        time.sleep(2.0)  # discovery and the first heartbeats would have come by now
        assert log.lines() == []
        with open(os.path.join(s.data_dir, "ankled.log")) as f:
            assert "DDS on domain" not in f.read()
    finally:
        s.stop()
        log.stop()
