"""A device whose drives do not report their own effort (docs/safety.md, "A load cell frozen while
the legs stand still"): the bus description of the simulated device with every leg's `effort`
left out, as for a drive whose EDS has no torque actual (0x6077). The supervisor then cannot see a
load cell frozen while the foot is held, so the boot says so in its log and an active program is
refused in words (409 `wrong_state` naming the legs), while a passive plan is still created."""
import os
import re
import subprocess
import tempfile

from conftest import ANKLED, SHORT_PLAN, Server, new_patient


def test_active_programs_are_refused_and_the_boot_says_why(tmp_path):
    default = subprocess.run([ANKLED, "--print-default-config"], capture_output=True, text=True,
                             timeout=30, check=True).stdout
    assert re.search(r"^effort = \{ index = 0x6077", default, re.M), "the default maps the effort"
    config = "".join(line for line in default.splitlines(keepends=True)
                     if not line.startswith("effort = "))
    config, dds_off = re.subn(r"(\[dds\][^\n]*\n)enabled = true", r"\1enabled = false", config)
    assert dds_off == 1  # DDS is not what this test is about
    data_dir = tempfile.mkdtemp(prefix="ankled-no-effort-", dir=str(tmp_path))
    cfg = os.path.join(data_dir, "ankled.toml")
    with open(cfg, "w") as f:
        f.write(config)
    server = Server(data_dir=data_dir, extra=["--config", cfg])
    try:
        server.add_users()
        server.start()
        c = server.login("therapist")
        p = new_patient(c)
        r = c.post("/sessions", {"patient_id": p["id"], "active": {"mode": "isometric"}})
        assert r.status_code == 409, r.text
        error = r.json()["error"]
        assert error["code"] == "wrong_state" and error["field"] == "active", r.text
        assert "leg1,leg2,leg3" in error["message"] and "0x6077" in error["message"], r.text
        assert c.post("/sessions", {"patient_id": p["id"], "plan": SHORT_PLAN}).status_code == 201
        with open(os.path.join(data_dir, "ankled.log")) as f:
            log = f.read()
        assert re.search(r"event=device_booted\b.*\beffort=missing:leg1,leg2,leg3\b", log), log[-3000:]
    finally:
        server.stop()
