"""A second device from its bus description alone (docs/can.md, "Bringing up a drive from its
EDS"): docs/examples/second-device.toml differs from the default in node ids, identity, units
(4096 increments per 5 mm), polarity (inverted), PDO numbers, homing method and where the
forces come from (a separate CiA 404-like measuring node). `ankled run
--bus-config` runs a session on the simulator configured by the same file (in process, on
simulated time, and as `ankle-sim --config` over the udp: bus) with the pose error of the
default description within 0.01 deg; on the bus every PDO is the described one and none of the
default's is sent."""
import configparser
import json
import os
import subprocess

from peers import ANKLE_SIM, ANKLED, LOADED_BUS_TIMEOUT_MS, ROOT, free_udp_bus, read_trace, start_sim

SECOND = os.path.join(ROOT, "docs/examples/second-device.toml")
SHORT = ["--profile", "blended", "--motion", "plantarflexion_dorsiflexion", "--amplitude-deg", "4",
         "--omega-max-deg-s", "8", "--ramp-s", "0.5"]


def run(*args, timeout=300):
    r = subprocess.run([ANKLED, "run", "--no-dds", *args], capture_output=True, text=True,
                       timeout=timeout)
    assert r.stdout.startswith("{"), f"exit {r.returncode}: {r.stderr[-3000:]}"
    summary = json.loads(r.stdout)
    assert r.returncode == 0 and summary["state"] == "completed", \
        f"exit {r.returncode}, {summary['state']}: {summary['safety_events']} {r.stderr[-2000:]}"
    assert summary["safety_events"] == [], summary["safety_events"]
    return summary


def pose_error_deg(summary):
    """How far the reached range is from the plan's amplitude, the worse direction."""
    plan = summary["plan"]
    return max(max(abs(rep["rom_positive_deg"] - plan["amplitude_deg"]),
                   abs(rep["rom_negative_deg"] - plan["amplitude_neg_deg"]))
               for rep in summary["repetitions"])


def test_second_device_on_simulated_time():
    default = run("--preset", "paper", "--cycles", "1", "--fast")
    second = run("--preset", "paper", "--cycles", "1", "--fast", "--bus-config", SECOND)
    print(f"pose error: default {pose_error_deg(default):.4f} deg, second device "
          f"{pose_error_deg(second):.4f} deg")
    assert pose_error_deg(second) <= pose_error_deg(default) + 0.01


def test_second_device_over_the_udp_bus(tmp_path):
    errors = {}
    for name, config in (("default", None), ("second", SECOND)):
        uri = f"udp:127.0.0.1:{free_udp_bus()}"
        trace = os.path.join(str(tmp_path), f"{name}.log")
        sim_args = ["--config", config] if config else []
        sim = start_sim(uri, str(tmp_path), *sim_args, can_log=trace)
        try:
            # The pose, not the loop's timing, is under test: peers.loaded_bus_settings's time-outs.
            ms = str(LOADED_BUS_TIMEOUT_MS)
            args = ["--can", uri, "--rate-hz", "100", "--feedback-timeout-ms", ms, "--force-missing-ms", ms, *SHORT]
            if config:
                args += ["--bus-config", config]
            errors[name] = pose_error_deg(run(*args))
        finally:
            sim.stop()
        if name != "second":
            continue
        ids = {cob for _, cob, _ in read_trace(trace)}
        for node in (21, 22, 23):
            # RPDO2 out; TPDO2 (position), TPDO3 (velocity) back; no TPDO4 (switched off).
            for cob in (0x300 + node, 0x280 + node, 0x380 + node):
                assert cob in ids, f"no frame 0x{cob:03X} on the bus"
            assert 0x480 + node not in ids, f"node {node}'s TPDO4 is on"
        assert 0x1A8 in ids, "the measuring node 40's TPDO1 (the three forces)"
        for cob in (0x201, 0x202, 0x203, 0x181, 0x182, 0x183, 0x20A, 0x18A):
            assert cob not in ids, f"the default's 0x{cob:03X} is on the bus"
        assert 0x21E in ids and 0x19E in ids, "the I/O node 30's RPDO1 and TPDO1"
    print(f"pose error over udp: default {errors['default']:.4f} deg, second device "
          f"{errors['second']:.4f} deg")
    assert errors["second"] <= errors["default"] + 0.01


def dcf_values(path):
    """{section: ParameterValue as a number} of a DCF, and its NodeID."""
    ini = configparser.ConfigParser(interpolation=None, strict=True)
    ini.optionxform = str
    ini.read(path)
    values = {s: int(ini[s]["ParameterValue"], 0) for s in ini.sections() if "ParameterValue" in ini[s]}
    return int(ini["DeviceComissioning"]["NodeID"], 0), values


def test_the_second_devices_dcfs_hold_the_values_its_description_configures(tmp_path):
    """`ankle-sim --config second-device.toml --write-dcf DIR`: the master the description
    configures boots the simulator so described; each node's DCF, named as the description's
    `dcf`, holds what that boot wrote: the described PDO numbers with their mappings (forces from
    node 40, none in the drives' TPDOs), every other PDO off, the CiA 302 settings."""
    r = subprocess.run([ANKLE_SIM, "--config", SECOND, "--write-dcf", str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    off = 0x80000000
    for node in (21, 22, 23):
        node_id, v = dcf_values(tmp_path / f"second-node-{node}.dcf")
        assert node_id == node
        want = {"1401sub1": 0x300 + node, "1601sub0": 2, "1601sub1": 0x60400010, "1601sub2": 0x607A0020,
                "1801sub1": 0x280 + node, "1A01sub0": 2, "1A01sub1": 0x60410010, "1A01sub2": 0x60640020,
                "1802sub1": 0x380 + node, "1A02sub0": 1, "1A02sub1": 0x606C0020, "1017": 100,
                "1016sub1": 0x007F0096, "1029sub1": 0, "6007": 3, "605A": 2, "6060": 8}
        got = {k: v.get(k) for k in want}
        assert got == want, f"node {node}: {got}"
        for record in ("1400sub1", "1800sub1", "1803sub1"):
            assert v[record] & off, f"node {node}: {record} = {v[record]:#x}, not switched off"
    node_id, v = dcf_values(tmp_path / "second-node-30.dcf")
    assert (node_id, v["1400sub1"], v["1800sub1"], v["6206sub1"], v["6207sub1"]) == (30, 0x21E, 0x19E, 1, 0), v
    node_id, v = dcf_values(tmp_path / "second-node-40.dcf")
    assert node_id == 40
    assert [v.get(f"1A00sub{i}") for i in range(4)] == [3, 0x71300110, 0x71300210, 0x71300310], v
    assert v["1800sub1"] == 0x1A8 and v["1017"] == 100 and v["1016sub1"] == 0x007F0096, v
