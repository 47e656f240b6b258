"""Homing faults injected from ankle-sim's command line (docs/can.md, "Homing"; docs/safety.md,
"Homing"), with two real processes on one udp: bus: `ankle-sim --config
docs/examples/incremental-device.toml --inject strap-open@0 --inject FAULT` as the robot (its
legs' incremental encoders homed by method 17) and `ankled` with the same description as its
master, over REST. A leg whose limit switches never close ends in `homing_error` (its drive's
statusword bit 13: the leg, method 17 and its node named); a leg against an obstacle stops at
homing's force limit (`force_over_limit` at 100 N, not a session's 300 N). Either way the session
state is `aborted`, the fault latched, and the leg is back in cyclic synchronous position.
Run by ctest (interop.homing_faults) in a loopback-only network namespace."""
import os
import re
import tempfile
import time

import pytest

from peers import loaded_bus_settings, ROOT, free_udp_bus, read_trace, start_sim

import sys
sys.path.insert(0, os.path.join(ROOT, "tests/api"))
from conftest import Server, _contract_checked  # noqa: E402,F401  (tests/api/conftest.py; the contract checks)

INCREMENTAL = os.path.join(ROOT, "docs/examples/incremental-device.toml")


class Robot:
    """ankle-sim with the incremental description and `faults` injected, and ankled on its bus."""

    def __init__(self, tmp, *faults):
        self.uri = f"udp:127.0.0.1:{free_udp_bus()}"
        self.trace = os.path.join(tmp, "bus.log")
        injects = [x for f in ("strap-open@0", *faults) for x in ("--inject", f)]
        self.sim = start_sim(self.uri, tmp, "--config", INCREMENTAL, *injects, can_log=self.trace)
        self.data_dir = tempfile.mkdtemp(prefix="ankled-homing-", dir=tmp)
        config = os.path.join(self.data_dir, "ankled.toml")
        with open(INCREMENTAL) as f:
            description = f.read()
        with open(config, "w") as f:  # peers.loaded_bus_settings says why
            f.write(f'[device]\ncan = "{self.uri}"\n' + loaded_bus_settings()
                    + description)
        self.server = Server(data_dir=self.data_dir, extra=["--config", config])
        self.server.add_users()
        self.server.start()
        self.client = self.server.login("therapist")

    def home_until_it_ends(self, timeout=90):
        """Reset, home (the strap is open: the injected strap-open), and wait for its end."""
        c = self.client
        deadline = time.time() + 10
        while not (c.device()["io_known"] and not c.device()["strap_closed"]):
            assert time.time() < deadline, c.device()
            time.sleep(0.05)
        d = c.device()
        assert d["homing_needed"], d
        if d["latched"]:
            assert c.post("/device/reset").status_code == 200
        r = c.post("/device/home")
        assert r.status_code == 200, r.text
        deadline = time.time() + timeout
        while True:
            d = c.device()
            if d["state"] in {"ready", "aborted"}:
                return d
            assert time.time() < deadline, d
            time.sleep(0.1)

    def safety_lines(self, kind):
        with open(os.path.join(self.data_dir, "ankled.log")) as f:
            return [line for line in f if "event=safety" in line and f"kind={kind} " in line]

    def modes_of(self, node):
        """The modes of operation (0x6060) the master wrote to `node`, in order."""
        return [d[4] for _, cob, d in read_trace(self.trace)
                if cob == 0x600 + node and len(d) == 8 and d[0] >> 5 == 1 and d[1:4] == b"\x60\x60\x00"]

    def stop(self):
        self.server.stop()
        self.sim.stop()


@pytest.fixture
def robot_with(tmp_path):
    made = []

    def make(*faults):
        r = Robot(str(tmp_path), *faults)
        made.append(r)
        return r

    yield make
    for r in made:
        r.stop()


def test_a_switch_that_never_closes_is_a_homing_error_naming_the_leg_method_and_node(robot_with):
    robot = robot_with("switch-broken:1@0")
    d = robot.home_until_it_ends()
    assert d["state"] == "aborted" and d["latched"], d
    assert "homing_error" in d["faults"], d["faults"]
    assert d["homing_needed"], "a leg that found no home is still unknown"
    lines = robot.safety_lines("homing_error")
    assert lines, robot.sim.output()[-2000:]
    assert re.search(r"\bleg=1\b.*\bnode=1\b.*\bvalue=17\b.*\blimit=1\b", lines[0]), lines[0]
    assert "node 1: homing error: no switch within the whole travel" in robot.sim.output(), robot.sim.output()
    time.sleep(0.5)
    assert robot.modes_of(1)[-2:] == [6, 8], f"leg 1 not put back into CSP: {robot.modes_of(1)}"


def test_a_leg_against_an_obstacle_stops_at_the_homing_force_limit(robot_with):
    # 200 N from the start (kObstacleForceN at 100 N/s): within a session's 300 N, not homing's 100 N.
    robot = robot_with("obstacle:1@0")
    time.sleep(2.5)  # the obstacle's force has risen to its 200 N
    d = robot.home_until_it_ends()
    assert d["state"] == "aborted" and d["latched"], d
    assert "force_over_limit" in d["faults"], d["faults"]
    assert "homing_error" not in d["faults"], d["faults"]
    lines = robot.safety_lines("force_over_limit")
    assert lines, robot.sim.output()[-2000:]
    assert re.search(r"\bleg=1\b.*\bnode=1\b.*\blimit=100\b", lines[0]), lines[0]
    assert d["homing_needed"], d
