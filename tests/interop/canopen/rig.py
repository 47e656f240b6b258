"""A robot made of peers on one udp: bus for the tests of the real daemon against them: ankle-sim
simulating every node but those left to node-canopen (`--omit-node`), the node-canopen drive(s),
and ankled with `[device] can` on the bus, driven over REST as tests/api does (its conftest's
Server and contract checks). ankle-sim's --can-log is the trace of the whole bus."""
import os
import subprocess
import sys
import tempfile
import time

from peers import ANKLED, LOADED_BUS_TIMEOUT_MS, loaded_bus_settings, ROOT, bus_description, free_udp_bus, read_trace, start_drive, start_sim

sys.path.insert(0, os.path.join(ROOT, "tests/api"))
from conftest import SHORT_PLAN, Server, new_patient  # noqa: E402  (tests/api/conftest.py)

DRIVE_NODE = 2
ENABLE = 0x0F          # controlword "enable operation" under mask 0x8F
OPERATION_ENABLED = 0x27  # statusword under mask 0x6F


class Rig:
    def __init__(self, tmp, variant="conforming", node=DRIVE_NODE, force_missing_ms=LOADED_BUS_TIMEOUT_MS):
        self.tmp = str(tmp)
        self.uri = f"udp:127.0.0.1:{free_udp_bus()}"
        self.trace = os.path.join(self.tmp, "bus.log")
        self.node = node
        self.sim = start_sim(self.uri, self.tmp, "--omit-node", str(node), can_log=self.trace)
        self.drive = start_drive(self.uri, self.tmp, node, variant)
        self.data_dir = tempfile.mkdtemp(prefix="ankled-canopen-", dir=self.tmp)
        self.config = os.path.join(self.data_dir, "ankled.toml")
        with open(self.config, "w") as f:  # peers.loaded_bus_settings says why
            f.write(f'[device]\ncan = "{self.uri}"\n' + loaded_bus_settings(force_missing_ms)
                    + bus_description(node_canopen=(node,)))
        self.server = None

    def daemon(self, health=200):
        """ankled on the bus, serving REST; its log in data_dir/ankled.log. `health`: the status
        /health must answer (503 when the master refuses the device at boot)."""
        self.server = Server(data_dir=self.data_dir, extra=["--config", self.config])
        self.server.add_users()
        self.server.start(health=health)
        return self.server.login("therapist")

    def refused_run(self, timeout=60):
        """`ankled run` (the headless CLI) on the bus when its boot must fail: (exit status,
        stderr)."""
        r = subprocess.run([ANKLED, "run", "--preset", "paper", "--cycles", "1", "--can", self.uri, "--bus-config", self.config, "--rate-hz", "100",
                            "--feedback-timeout-ms", str(LOADED_BUS_TIMEOUT_MS), "--force-missing-ms", str(LOADED_BUS_TIMEOUT_MS),
                            "--no-dds", "--timeout-s", "10"], capture_output=True, text=True, timeout=timeout)
        return r.returncode, r.stderr

    def log(self):
        with open(os.path.join(self.data_dir, "ankled.log")) as f:
            return f.read()

    def frames(self):
        return read_trace(self.trace)

    def stop(self):
        if self.server:
            self.server.stop()
        self.drive.stop()
        self.sim.stop()


def session(c, plan=None):
    """A new patient, a saved plan and a session of it; the session's id."""
    p = new_patient(c)
    r = c.post(f"/patients/{p['id']}/plans", {"plan": plan or SHORT_PLAN})
    assert r.status_code == 201, r.text
    r = c.post("/sessions", {"patient_id": p["id"], "plan": plan or SHORT_PLAN})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def nothing_moved(rig):
    """No drive was enabled and no target changed, on the bus and by the drive's own account."""
    frames = rig.frames()
    enables = [(hex(cob), d.hex()) for _, cob, d in frames
               if 0x201 <= cob <= 0x203 and len(d) >= 2 and d[0] & 0x8F == ENABLE]
    assert not enables, f"enable operation sent: {enables[:5]}"
    for cob in (0x201, 0x202, 0x203):
        targets = {int.from_bytes(d[2:6], "little", signed=True) for _, c_, d in frames if c_ == cob and len(d) >= 6}
        assert len(targets) <= 1, f"targets of {cob:#x} changed: {sorted(targets)[:5]}"
    enabled = [(hex(cob), d.hex()) for _, cob, d in frames
               if 0x181 <= cob <= 0x183 and len(d) >= 2 and d[0] & 0x6F == OPERATION_ENABLED]
    assert not enabled, f"a drive reported operation enabled: {enabled[:5]}"
    assert "power state operation_enabled" not in rig.drive.output(), rig.drive.output()


def wait_for(probe, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        v = probe()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
