"""A second device from its bus description alone (docs/can.md, "Bringing up a drive from its
EDS"): docs/examples/second-device.toml differs from the default in node ids, identity, units
(4096 increments per 5 mm), polarity (inverted), PDO numbers, homing method and where the
forces come from (a separate CiA 404-like measuring node). `ankled run
--bus-config` runs a session on the simulator configured by the same file (in process, on
simulated time, and as `ankle-sim --config` over the udp: bus) with the pose error of the
default description within 0.01 deg; on the bus every PDO is the described one and none of the
default's is sent."""
import json
import os
import subprocess

from peers import ANKLED, ROOT, free_udp_bus, read_trace, start_sim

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
            args = ["--can", uri, "--rate-hz", "100", *SHORT]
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
