"""A session's bus as Wireshark's CANopen dissector sees it (docs/can.md, "Independent peers"):
ankled with ankle-sim over the udp: bus runs a session, ankle-sim's candump trace is converted to
pcap with the SocketCAN link type (candump_to_pcap.py), and tshark, decoding CAN as CANopen
(`-d can.subdissector,canopen`), finds no malformed frame and no expert warning. The same
filter on the trace with one malformed frame added prints that frame, so the check can fail.
The master's boot time and the bus load of the trace are printed (bench/README.md). Run by ctest
(interop.canopen_tshark) in a loopback-only network namespace."""
import os
import shutil
import subprocess

import pytest

from bus_figures import figures
from candump_to_pcap import convert
from peers import free_udp_bus, loaded_bus_settings, read_trace, start_sim
from rig import Server, session
from conftest import _contract_checked  # noqa: F401  (every response checked against docs/openapi.json)

PROBLEMS = "_ws.malformed || _ws.expert.severity >= warning"
DECODE = ["-d", "can.subdissector,canopen"]


def tshark(pcap, display_filter, *fields):
    argv = ["tshark", "-n", "-r", pcap, *DECODE, "-Y", display_filter]
    if fields:
        argv += ["-T", "fields"] + [x for f in fields for x in ("-e", f)]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return [line for line in r.stdout.splitlines() if line.strip()]


def to_pcap(trace, pcap, extra_lines=()):
    with open(trace) as src, open(pcap, "wb") as out:
        return convert(list(src) + list(extra_lines), out)


@pytest.fixture(scope="module")
def session_trace(tmp_path_factory):
    tmp = str(tmp_path_factory.mktemp("tshark"))
    uri = f"udp:127.0.0.1:{free_udp_bus()}"
    trace = os.path.join(tmp, "bus.log")
    sim = start_sim(uri, tmp, can_log=trace)
    config = os.path.join(tmp, "ankled.toml")
    with open(config, "w") as f:
        # The trace, not the loop's timing, is under test here: peers.loaded_bus_settings, so
        # that a loaded machine's pause of the simulator process (3 missed force readings make a
        # quick stop) does not end the session. bench/README's 500 Hz bus load is this test with
        # ANKLE_TSHARK_RATE_HZ=500.
        rate_hz = int(os.environ.get("ANKLE_TSHARK_RATE_HZ", "100"))
        f.write(f'[device]\ncan = "{uri}"\n'
                + loaded_bus_settings(rate_hz=rate_hz))
    server = Server(data_dir=os.path.join(tmp, "data"), extra=["--config", config])
    os.makedirs(server.data_dir)
    try:
        server.add_users()
        server.start()
        c = server.login("therapist")
        c.make_ready()
        sid = session(c)
        assert c.post(f"/sessions/{sid}/start").status_code == 200
        done = c.wait_session(sid, {"completed", "aborted", "stopped"}, timeout=90)
        assert done["state"] == "completed", done["events"]
    finally:
        server.stop()
        sim.stop()
    shutil.copy(trace, os.path.join(tmp, "session.log"))
    return os.path.join(tmp, "session.log")


def test_the_session_trace_has_no_malformed_frame_and_no_expert_warning(session_trace, tmp_path):
    pcap = str(tmp_path / "session.pcap")
    n = to_pcap(session_trace, pcap)
    assert n > 1000, f"only {n} frames in the session's trace"
    # Every frame reached the CANopen dissector (an empty problem list would mean nothing else).
    decoded = tshark(pcap, "canopen", "frame.number")
    assert len(decoded) == n, f"{len(decoded)} of {n} frames decoded as CANopen"
    problems = tshark(pcap, PROBLEMS)
    assert problems == [], "\n".join(problems[:20])
    f = figures(read_trace(session_trace))
    print(f"\nmaster boot {f['boot_s']:.3f} s; bus load {100 * f['load']:.1f} % "
          f"(busiest second {100 * f['peak_load']:.1f} %) at {f['sync_hz']:.0f} SYNC/s")
    assert f["load"] < 0.80, "over the 80 % the master refuses at start-up"


@pytest.mark.parametrize("bad", ["602#40", "0FA#3081", "000#01"], ids=["sdo-1-byte", "emcy-2-bytes", "nmt-1-byte"])
def test_the_check_catches_one_malformed_frame(session_trace, tmp_path, bad):
    pcap = str(tmp_path / "bad.pcap")
    t = read_trace(session_trace)[-1][0] + 0.001
    n = to_pcap(session_trace, pcap, [f"({t:.6f}) can0 {bad}\n"])
    problems = tshark(pcap, PROBLEMS, "frame.number")
    assert problems == [str(n)], f"expected exactly frame {n} ({bad}), got {problems[:10]}"
