"""The nodes protect themselves when the master is gone (docs/can.md, docs/safety.md), with two real
processes on the UDP bus: `ankle-sim --bus udp:... --can-log` as the robot and `ankled` with
`[device] can = "udp:..."` as the master. The reaction is measured on ankle-sim's own candump
trace (the bus as the nodes see it): the last heartbeat of the master (0x77F) against each
node's EMCY 0x8130, which carries the drive's statusword after its reaction, or the I/O node's
outputs. Then what the daemon makes of it: after a stall, a latched fault and no motion until a
reset, which starts the nodes again; after a restart, an interrupted session, drives disabled,
reset and home, and a new session."""
import os
import random
import re
import signal
import socket
import subprocess
import tempfile
import time

import pytest

from conftest import SHORT_PLAN, Server, new_patient

ANKLE_SIM = os.environ.get("ANKLE_SIM_BIN",
                           os.path.join(os.path.dirname(__file__), "../../build/bin/ankle-sim"))
CONSUMER_S = 0.150  # the nodes' consumer time for the master's heartbeat (0x1016:01)
SYNC_S = 0.002      # one SYNC period at the default 500 Hz
DRIVES = (0x081, 0x082, 0x083)
IO = 0x08A
LINE = re.compile(r"\((\d+\.\d+)\) \S+ ([0-9A-F]{3})#([0-9A-F]*)")


def free_udp_bus():
    """A base port with the bus's 8 ports free (the UDP bus takes PORT .. PORT+7)."""
    for _ in range(100):
        base = random.randrange(20000, 60000, 8)
        socks = []
        try:
            for p in range(base, base + 8):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", p))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no free UDP port range")


def read_trace(path):
    """[(t, id, bytes)] of a candump log."""
    out = []
    with open(path) as f:
        for line in f:
            m = LINE.match(line)
            if m:
                out.append((float(m[1]), int(m[2], 16), bytes.fromhex(m[3])))
    return out


class Robot:
    """ankle-sim on a fresh UDP bus, tracing it, its reaction lines collected."""

    def __init__(self, tmp):
        self.port = free_udp_bus()
        self.uri = f"udp:127.0.0.1:{self.port}"
        self.trace = os.path.join(tmp, "sim.log")
        self.out_path = os.path.join(tmp, "sim.out")
        self.out = open(self.out_path, "w")
        self.proc = subprocess.Popen([ANKLE_SIM, "--bus", self.uri, "--can-log", self.trace],
                                     stdout=self.out, stderr=subprocess.STDOUT)
        time.sleep(0.2)  # bound its slot

    def reactions(self):
        with open(self.out_path) as f:
            return [line.strip() for line in f if " node " in line]

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(timeout=10)
        self.out.close()


def daemon_on(robot, data_dir=None):
    data_dir = data_dir or tempfile.mkdtemp(prefix="ankled-ml-")
    cfg = os.path.join(data_dir, "ankled.toml")
    # The feedback and load-cell time-outs are raised from 10 and 6 ms to 250 ms for these tests
    # only: on a loaded 2-core VM the host takes a vCPU away for up to ~110 ms now and then, so
    # ankle-sim's answers can be that late (docs/can.md, "Timing on a loaded host"; CI saw the
    # move to neutral after the reset stopped by force_missing at 6 ms), and what is tested here
    # is the nodes' reaction to a silent master, which no daemon setting takes part in.
    # The nodes' consumer time is what these tests measure: ankled's own 150 ms, not the
    # harness's stall-tolerant one (conftest.stall_tolerant).
    with open(cfg, "w") as f:
        f.write(f'[device]\ncan = "{robot.uri}"\nmaster_heartbeat_consumer_ms = 150\n'
                '[dds]\nenabled = false\n'
                '[safety]\nfeedback_timeout_ms = 250.0\nforce_missing_ms = 250.0\n')
    return Server(data_dir=data_dir, extra=["--config", cfg])


def start_moving(c):
    """A session on its way (a long plan), well into its motion."""
    c.make_ready()
    p = new_patient(c)
    sid = c.post("/sessions", {"patient_id": p["id"], "plan": dict(SHORT_PLAN, cycles=20)}).json()["id"]
    assert c.post(f"/sessions/{sid}/start").status_code == 200
    c.wait_device("running")
    time.sleep(0.7)  # on the move, past the plan's first ramp
    return sid


def reaction_on_trace(trace, after_s):
    """The master's last heartbeat before the nodes reacted, and each node's EMCY 0x8130."""
    records = read_trace(trace)
    emcy = {}
    for t, cob, data in records:
        if t >= after_s and cob in DRIVES + (IO,) and len(data) == 8 and data[:2] == b"\x30\x81":
            emcy.setdefault(cob, (t, data))
    assert set(emcy) == set(DRIVES + (IO,)), f"EMCY 0x8130 from {sorted(map(hex, emcy))} only"
    first = min(t for t, _ in emcy.values())
    heartbeats = [t for t, cob, _ in records if cob == 0x77F and t < first]
    assert heartbeats, "no heartbeat of the master in the trace"
    last_hb = heartbeats[-1]
    # It was moving: the last TPDO1s before the loss say operation enabled, and a leg moved.
    status = {cob: data for t, cob, data in records if 0x181 <= cob <= 0x183 and t < first}
    assert all(int.from_bytes(d[:2], "little") & 0x6F == 0x27 for d in status.values()), status
    speeds = [abs(int.from_bytes(d[2:6], "little", signed=True))
              for t, cob, d in records if 0x281 <= cob <= 0x283 and last_hb - 0.2 < t < first]
    assert max(speeds) > 500, f"no leg moving faster than 0.5 mm/s: {max(speeds)} um/s"
    return last_hb, emcy


def assert_protected_in_time(last_hb, emcy):
    for cob in DRIVES:
        t, data = emcy[cob]
        statusword = data[3] | data[4] << 8
        assert statusword & 0x6F == 0x07, f"drive {cob - 0x80}: statusword {statusword:#06x}"
        assert data[2] & 0x10, "error register: communication"
        assert t - last_hb <= CONSUMER_S + SYNC_S, f"drive {cob - 0x80} quick-stopping after {t - last_hb:.4f} s"
        assert t - last_hb >= CONSUMER_S - 0.001, f"drive {cob - 0x80} early: {t - last_hb:.4f} s"
    t, data = emcy[IO]
    assert data[3] & 1 == 0, "the I/O node dropped the buckle output"
    assert t - last_hb <= CONSUMER_S + SYNC_S, f"buckle released after {t - last_hb:.4f} s"


@pytest.fixture
def robot(tmp_path):
    r = Robot(str(tmp_path))
    yield r
    r.stop()


def test_kill_9_mid_motion_every_drive_quick_stops_and_the_buckle_is_released(robot):
    s = daemon_on(robot)
    s.add_users()
    s.start()
    try:
        c = s.login("therapist")
        start_moving(c)
        killed_at = time.time()
        s.proc.send_signal(signal.SIGKILL)
        s.proc.wait(timeout=10)
        s.proc.stdout.close()
        s.proc = None
        time.sleep(0.5)
        robot.stop()
        last_hb, emcy = reaction_on_trace(robot.trace, killed_at - 1.0)
        # On a loaded machine the signal takes effect after a scheduling delay, and a heartbeat
        # sent just before it is traced a little later: allow up to two periods (100 ms); the
        # reaction itself is timed from the last heartbeat on the trace.
        assert last_hb <= killed_at + 0.1, "heartbeats after the kill?"
        assert_protected_in_time(last_hb, emcy)
        lines = robot.reactions()
        for node in (1, 2, 3, 10):
            assert any(f"node {node}: master heartbeat (node 0x7F) lost" in x for x in lines), lines
            assert any(f"node {node}: NMT pre-operational" in x for x in lines), lines
        for node in (1, 2, 3):
            assert any(f"node {node}: quick stop (0x6007 = 3)" in x for x in lines), lines
            assert any(f"node {node}: at rest after" in x and "switch on disabled" in x for x in lines), lines
        assert any("node 10: buckle released" in x for x in lines), lines
    finally:
        s.stop()


def test_kill_stop_the_nodes_react_and_after_cont_the_daemon_latches_until_reset(robot):
    s = daemon_on(robot)
    s.add_users()
    s.start()
    try:
        c = s.login("therapist")
        sid = start_moving(c)
        stopped_at = time.time()
        s.proc.send_signal(signal.SIGSTOP)
        try:
            time.sleep(0.6)
            last_hb, emcy = reaction_on_trace(robot.trace, stopped_at - 1.0)  # read live
            assert last_hb <= stopped_at + 0.1, "heartbeats after the stop?"
            assert_protected_in_time(last_hb, emcy)
        finally:
            s.proc.send_signal(signal.SIGCONT)  # else it could not even be stopped

        d = c.wait_device("aborted", timeout=10)
        assert d["latched"] and "master_loss" in d["faults"], d
        assert "node_not_operational" in d["faults"], d
        assert d["buckle_powered"] is False
        assert all(x["nmt"] == "pre_operational" for x in d["drives"]), d["drives"]
        assert d["io_nmt"] == "pre_operational"
        # The drives' states as they are now: read by SDO (no TPDO comes from a pre-operational
        # node), not the last TPDO before the stall.
        deadline = time.time() + 2
        while any(x["state"] != "switch_on_disabled" for x in c.device()["drives"]):
            assert time.time() < deadline, c.device()["drives"]
            time.sleep(0.05)
        assert c.wait_session(sid, {"aborted"})["state"] == "aborted"
        events = c.get(f"/sessions/{sid}").json()["events"]
        assert any(e["kind"] == "master_loss" for e in events), events
        # Nothing moves until a therapist resets.
        assert c.post("/device/home").status_code == 409
        p = new_patient(c)
        sid2 = c.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}).json()["id"]
        assert c.post(f"/sessions/{sid2}/start").status_code == 409
        time.sleep(0.3)
        assert all(x["state"] != "operation_enabled" for x in c.device()["drives"])
        # The reset starts the nodes again (NMT start); home enables and moves to neutral.
        r = c.post("/device/reset")
        assert r.status_code == 200, r.text
        d = c.device()
        assert not d["latched"] and d["state"] == "idle", d
        assert all(x["nmt"] == "operational" for x in d["drives"]) and d["io_nmt"] == "operational", d
        assert all(x["state"] != "operation_enabled" for x in d["drives"]), "a reset enables nothing"
        assert c.post("/device/home").status_code == 200
        c.wait_device("ready")
        assert c.post(f"/sessions/{sid2}/start").status_code == 200
        done = c.wait_session(sid2, {"completed", "aborted", "stopped"}, timeout=60)
        assert done["state"] == "completed", done["events"]
        assert any("heard again" in x for x in robot.reactions())
    finally:
        s.stop()


def test_restart_after_kill_finds_the_session_interrupted_and_the_nodes_protected(robot):
    s = daemon_on(robot)
    s.add_users()
    s.start()
    try:
        c = s.login("therapist")
        sid = start_moving(c)
        s.proc.send_signal(signal.SIGKILL)
        s.proc.wait(timeout=10)
        s.proc.stdout.close()
        s.proc = None
        time.sleep(0.5)  # the nodes have protected themselves
        s.start()  # the same data and bus: the daemon comes back
        c = s.login("therapist")
        assert c.get(f"/sessions/{sid}").json()["state"] == "interrupted"
        d = c.device()
        assert d["state"] == "idle" and d["latched"], d
        # What the therapist sees: the restart, and that the nodes had lost their master
        # (found in their error registers and history before the boot reset them).
        assert "restart" in d["faults"] and "master_loss" in d["faults"], d
        assert d["buckle_powered"] is False
        time.sleep(0.5)
        d = c.device()
        assert all(x["state"] == "switch_on_disabled" for x in d["drives"]), d["drives"]
        assert c.post("/device/home").status_code == 409
        assert c.post("/device/reset").status_code == 200
        assert c.post("/device/home").status_code == 200
        c.wait_device("ready")
        p = new_patient(c)
        sid2 = c.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}).json()["id"]
        assert c.post(f"/sessions/{sid2}/start").status_code == 200
        done = c.wait_session(sid2, {"completed", "aborted", "stopped"}, timeout=60)
        assert done["state"] == "completed", done["events"]
    finally:
        s.stop()
