"""A device the master refuses at boot (docs/can.md, "What the master checks"; issue 23): `ankled`
serves on with it refused instead of exiting. On the UDP bus, `ankle-sim --omit-node 2` is the
robot with drive 2 missing, so the master's boot refuses node 2 at its boot-up step. What an
integrator and a therapist then see: /health 503 `device_refused` for a monitoring system,
GET /device (and the WebSocket's snapshot) in state `refused` naming the node, the step and why,
every command and session start refused 503 `device_refused`, the e-stop still answered, the
refusal in the log and the metrics, and nothing on the bus after the refusal but NMT stop
to all nodes: no SYNC, no RPDO."""
import os
import re
import signal
import subprocess
import tempfile
import time

import requests

from conftest import SHORT_PLAN, Server, call, connect, new_patient
from test_master_loss import ANKLE_SIM, free_udp_bus, read_trace  # the same robot on the bus

MISSING = 2


def test_a_robot_with_a_drive_missing_is_served_refused_and_nothing_moves(tmp_path):
    uri = f"udp:127.0.0.1:{free_udp_bus()}"
    trace = str(tmp_path / "bus.log")
    sim = subprocess.Popen([ANKLE_SIM, "--bus", uri, "--can-log", trace, "--omit-node", str(MISSING)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    server = None
    try:
        time.sleep(0.2)  # bound its slot
        data_dir = tempfile.mkdtemp(prefix="ankled-refused-", dir=str(tmp_path))
        cfg = os.path.join(data_dir, "ankled.toml")
        with open(cfg, "w") as f:
            f.write(f'[device]\ncan = "{uri}"\n[dds]\nenabled = false\n')
        server = Server(data_dir=data_dir, extra=["--config", cfg])
        server.add_users()
        server.start(health=503)
        refused_at = time.time()

        h = requests.get(server.base + "/health", timeout=10)
        assert h.status_code == 503, h.text
        assert h.json()["error"]["code"] == "device_refused"
        refusal = h.json()["error"]["refusal"]
        assert refusal["node"] == MISSING and refusal["step"] == "boot-up", refusal
        assert refusal["object"] is None and refusal["abort_code"] is None, refusal
        assert re.search(r"no boot-up", refusal["why"]), refusal

        c = server.login("therapist")
        d = c.device()
        assert d["state"] == "refused" and d["refusal"] == refusal and not d["live"], d
        assert d["force_n"] == [None, None, None] and d["session_id"] is None, d
        ws = connect(server, c)
        try:
            hello = call(ws, "subscribe", {"topics": ["telemetry", "session", "safety"]})
            assert hello["result"]["snapshot"]["state"] == "refused", hello
        finally:
            ws.close()

        for command in ("reset", "home", "disable"):
            r = c.post(f"/device/{command}")
            assert r.status_code == 503 and r.json()["error"]["code"] == "device_refused", r.text
            assert f"node {MISSING}" in r.json()["error"]["message"], r.text
        p = new_patient(c)
        sid = c.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}).json()["id"]
        r = c.post(f"/sessions/{sid}/start")
        assert r.status_code == 503 and r.json()["error"]["code"] == "device_refused", r.text
        assert c.get(f"/sessions/{sid}").json()["state"] == "created"
        assert requests.post(server.base + "/device/estop", timeout=10).status_code == 200  # always safe

        metrics = server.login("admin").get("/metrics").text
        assert re.search(r"^ankled_device_refused 1$", metrics, re.M), metrics

        with open(os.path.join(data_dir, "ankled.log")) as f:
            log = f.read()
        assert re.search(rf"event=boot_refused\b.*\bnode={MISSING}\b.*\bstep=boot-up\b", log), log[-3000:]
        assert "the device did not boot: node 2: boot step 'boot-up'" in log, log[-3000:]

        # The bus after the refusal: nothing from the master (no SYNC, no NMT start, no RPDO).
        time.sleep(max(0.0, refused_at + 1.0 - time.time()))
        frames = read_trace(trace)
        assert not [cob for _, cob, _ in frames if cob == 0x080], "SYNC after a refused boot"
        # The nodes booted before the refused one leave operational: NMT stop to all, the last
        # NMT command the master sent.
        nmt = [d for _, cob, d in frames if cob == 0x000]
        assert nmt and nmt[-1] == b"\x02\x00", f"the master's last NMT command: {nmt[-1:]}"
        assert not [cob for _, cob, _ in frames if (cob & 0x7F) in (1, 2, 3, 10)
                    and (cob & 0x780) in (0x200, 0x300, 0x400, 0x500)], "an RPDO after a refused boot"
        assert server.proc.poll() is None, "ankled exited"
    finally:
        if server:
            server.stop()
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
