"""The real daemon (ankled) as the master of a node-canopen CiA 402 drive (drive/drive.js, written
from the profile) as node 2, with ankle-sim simulating the other nodes (--omit-node 2), all on
one udp: bus, driven over REST as tests/api does (log in, a patient and a plan, reset, home,
start). docs/can.md, "Independent peers":
- the conforming drive: a session completes, and the drive's own default PDOs (RPDO2, TPDO3,
  TPDO4, on at power-on) are switched off by the master: none of their COB-IDs on the bus;
- a drive wrong in one way is refused by name before anything moves (no drive enabled, no target
  changed on the bus): at boot (ankled serves on with the device refused: GET /device and
  /health name node, step, object and why, every command and session start is 503
  `device_refused`, the log has `event=boot_refused node=2`; `ankled run` exits 1 naming them)
  or, when it boots, by a latched fault that a reset cannot clear;
- a drive whose TPDO2 stops mid-session: the session ends aborted with `force_missing` within
  3 cycles of its last TPDO2 (this rig alone keeps the 3 cycles; the others raise the load cells'
  window as peers.loaded_bus_settings says).
Run by ctest (interop.canopen_drives) in a loopback-only network namespace."""
import re
import signal
import time

import pytest
import requests

from bus_figures import figures
from rig import DRIVE_NODE, SHORT_PLAN, Rig, nothing_moved, session, wait_for
from conftest import _contract_checked  # noqa: F401  (every response checked against docs/openapi.json)

NODE = DRIVE_NODE
BOOT_REFUSAL = re.compile(r"the device did not boot: node (\d+): boot step '([a-z-]+)' \(object (0x[0-9A-F]{4}:[0-9A-F]{2})\): (.+)")


@pytest.fixture
def rig_of(tmp_path):
    made = []

    def make(variant, name=None, **settings):
        (tmp_path / (name or variant)).mkdir(parents=True, exist_ok=True)
        r = Rig(tmp_path / (name or variant), variant, **settings)
        made.append(r)
        return r

    yield make
    for r in made:
        r.stop()


def test_the_conforming_node_canopen_drive_completes_a_session(rig_of):
    rig = rig_of("conforming")
    c = rig.daemon()
    c.make_ready()
    sid = session(c)
    assert c.post(f"/sessions/{sid}/start").status_code == 200
    done = c.wait_session(sid, {"completed", "aborted", "stopped"}, timeout=90)
    assert done["state"] == "completed", done["events"]
    assert "power state operation_enabled" in rig.drive.output(), rig.drive.output()
    # What the master uses, from the node-canopen drive: TPDO1 and TPDO2 of 6 bytes each.
    frames = rig.frames()
    assert any(cob == 0x180 + NODE and len(d) == 6 for _, cob, d in frames)
    assert any(cob == 0x280 + NODE and len(d) == 6 for _, cob, d in frames)
    f = figures(frames)
    print(f"\nmaster boot {f['boot_s']:.3f} s; bus load {100 * f['load']:.1f} % "
          f"(busiest second {100 * f['peak_load']:.1f} %) at {f['sync_hz']:.0f} SYNC/s")


def test_the_drives_own_default_pdos_are_switched_off_by_the_master(rig_of):
    rig = rig_of("conforming")
    c = rig.daemon()
    wait_for(lambda: all(x["nmt"] == "operational" for x in c.device()["drives"]), 10, "operational drives")
    time.sleep(1.0)  # a second of SYNCs after the boot
    # By SDO: the drive's own report of its PDOs when the master started it...
    out = rig.drive.output()
    started = [line for line in out.splitlines() if "PDOs at NMT start" in line]
    assert started, out
    assert all(f"{x}=off" in started[-1] for x in ("1401", "1802", "1803")), started[-1]
    # ...and on the bus: no RPDO2, TPDO3 or TPDO4 COB-ID of any drive.
    unused = sorted({hex(cob) for _, cob, _ in rig.frames() if (cob & 0x780) in (0x300, 0x380, 0x480) and 1 <= cob & 0x7F <= 3})
    assert not unused, f"frames of PDOs the master does not use: {unused}"


# (variant, boot step, object, what the reason must say: a regular expression)
BOOT_REFUSALS = [
    ("wrong-device-type", "identify", "0x1000:00", r"401|402"),
    ("no-csp", "drive-modes", "0x6502:00", r"cyclic synchronous|CSP|bit 7"),
    ("mode-not-taken", "mode", "0x6061:00", r"\b8\b"),
    ("no-0x1016", "master-heartbeat", "0x1016:01", r"heartbeat"),
    ("no-0x6007", "loss-reaction", "0x6007:00", r"stop|abort connection|master"),
    ("mapping-reads-back-different", "pdo-mapping", "0x1A01:01", r"read.*back|differ|written"),
]


@pytest.mark.parametrize("variant,step,obj,why", BOOT_REFUSALS, ids=[v[0] for v in BOOT_REFUSALS])
def test_a_drive_wrong_in_one_way_is_refused_at_boot_by_name_before_any_motion(tmp_path, rig_of, variant, step, obj, why):
    rig = rig_of(variant)
    c = rig.daemon(health=503)  # ankled serves on with the refusal
    # GET /device: refused, and by whom, which object and why.
    d = c.device()
    assert d["state"] == "refused" and not d["live"], d
    r = d["refusal"]
    assert (r["node"], r["step"], r["object"]) == (NODE, step, obj), r
    assert re.search(why, r["why"], re.I), f"the reason does not say why: {r}"
    if variant == "no-0x1016":
        # What the object protects against: the drive would not stop by itself without a master.
        assert r["abort_code"] == "0x06020000", r
        assert re.search(r"master|stop", r["protects"] or "", re.I), r
    # /health: 503 for a monitoring system, with the same refusal.
    h = requests.get(rig.server.base + "/health", timeout=10)
    assert h.status_code == 503 and h.json()["error"]["code"] == "device_refused", h.text
    assert h.json()["error"]["refusal"] == r
    # Every command and a session start: refused by name, never run.
    for command in ("reset", "home", "disable"):
        res = c.post(f"/device/{command}")
        assert res.status_code == 503 and res.json()["error"]["code"] == "device_refused", res.text
        assert f"node {NODE}" in res.json()["error"]["message"], res.text
    sid = session(c)
    res = c.post(f"/sessions/{sid}/start")
    assert res.status_code == 503 and res.json()["error"]["code"] == "device_refused", res.text
    assert c.get(f"/sessions/{sid}").json()["state"] == "created"
    # The log: the event line and the sentence, both naming node, step, object and why.
    log = rig.log()
    assert re.search(rf"event=boot_refused\b.*\bnode={NODE}\b.*\bstep={step}\b", log), "no log line event=boot_refused node=2"
    found = [m for m in (BOOT_REFUSAL.search(line) for line in log.splitlines()) if m]
    assert found, f"no boot refusal line:\n{log[-3000:]}"
    node, got_step, got_obj, reason = found[-1].groups()
    assert (int(node), got_step, got_obj.upper().replace("0X", "0x")) == (NODE, step, obj), found[-1].group(0)
    time.sleep(0.5)  # nothing goes out after the refusal, not even SYNCs
    nothing_moved(rig)
    frames = rig.frames()
    assert not any(cob == 0x080 for _, cob, _ in frames), "SYNC after a refused boot"
    nmt = [d for _, cob, d in frames if cob == 0x000]
    assert nmt and nmt[-1] == b"\x02\x00", f"no NMT stop to all nodes after the refusal: {nmt[-3:]}"


def test_ankled_run_exits_non_zero_naming_the_refusal(rig_of):
    rig = rig_of("no-0x1016")
    status, stderr = rig.refused_run()
    assert status == 1, f"ankled run exited {status}:\n{stderr[-3000:]}"
    found = [m for m in (BOOT_REFUSAL.search(line) for line in stderr.splitlines()) if m]
    assert found and found[-1].group(1, 2, 3) == (str(NODE), "master-heartbeat", "0x1016:01"), stderr[-3000:]
    assert re.search(rf"event=boot_refused\b.*\bnode={NODE}\b", stderr), stderr[-3000:]
    nothing_moved(rig)


# (variant, latched fault)
RUNTIME_REFUSALS = [("short-tpdo2", "pdo_length"), ("no-tpdo2", "force_missing")]


@pytest.mark.parametrize("variant,fault", RUNTIME_REFUSALS, ids=[v[0] for v in RUNTIME_REFUSALS])
def test_a_drive_without_valid_force_data_boots_but_nothing_moves(tmp_path, rig_of, variant, fault):
    rig = rig_of(variant)
    c = rig.daemon()
    d = wait_for(lambda: (lambda x: x if fault in x["faults"] else None)(c.device()), 10,
                 f"the latched fault {fault} in GET /device")
    assert d["latched"], d
    r = c.post("/device/reset")
    assert r.status_code == 409, r.text
    assert c.post("/device/home").status_code == 409
    time.sleep(0.5)
    assert fault in c.device()["faults"]
    if variant == "short-tpdo2":
        # The safety event names the leg (node 2), the received and the expected length.
        events = [line for line in rig.log().splitlines() if "pdo_length" in line]
        assert any(re.search(r"\bleg=2\b", e) and re.search(r"\bvalue=4\b", e) and re.search(r"\blimit=6\b", e)
                   for e in events), events[:5]
    nothing_moved(rig)


def longest_silence(frames, nodes, until=float("inf")):
    """The most SYNCs in a row that one of the drives `nodes` left without its TPDO2, in the
    frames before `until` (time.time()'s clock, as the trace's): what the master counts for
    force_missing. The trace is ankle-sim's, stamped as it reads: the SYNCs of a stall of its own
    come after the stall, before its answers to them."""
    silent, worst = dict.fromkeys(nodes, 0), 0
    for t, cob, _ in frames:
        if t > until:
            break
        if cob == 0x080:
            for n in silent:
                silent[n] += 1
                worst = max(worst, silent[n])
        elif cob - 0x280 in silent:
            silent[cob - 0x280] = 0
    return worst


def stop_tpdo2_mid_session(rig):
    """One try: the session started, the drive's TPDO2 stopped 0.7 s into it; the session when it
    has ended. None when the master stopped for another drive's load cell (before the TPDO2 stopped
    or after), and rightly: the trace shows a drive silent for 3 SYNCs in a row (a host's stall of
    one process, docs/can.md), the stopped drive only before its signal; such a stop with no such
    silence fails here as a false stop."""
    c = rig.daemon()
    signalled = float("inf")
    try:
        c.make_ready()
        sid = session(c, dict(SHORT_PLAN, cycles=20))
        assert c.post(f"/sessions/{sid}/start").status_code == 200, "the session did not start"
        c.wait_device("running")
        time.sleep(0.7)
        before = c.get(f"/sessions/{sid}").json()
        assert before["state"] == "running", before
        signalled = time.time()
        rig.drive.proc.send_signal(signal.SIGUSR1)
        done = c.wait_session(sid, {"completed", "aborted", "stopped"}, timeout=20)
        first = done["events"][0] if done["events"] else {}
        assert (first.get("kind"), first.get("leg")) == ("force_missing", NODE), done
        return done
    except AssertionError as e:
        time.sleep(0.5)  # a stalled ankle-sim has caught up, and its trace's writer flushed
        frames = rig.frames()
        others = [n for n in (1, 2, 3) if n != NODE]
        silence = max(longest_silence(frames, others), longest_silence(frames, (NODE,), signalled))
        assert silence >= 3 and "kind=force_missing" in rig.log(), (
            f"a stop other than the TPDO2's, with no drive silent 3 SYNCs on the bus (at most "
            f"{silence}): {e}")
        print(f"\na drive was silent for {silence} SYNCs; the master stopped rightly for it; "
              "tried again")
        return None


def test_a_drive_whose_tpdo2_stops_mid_session_aborts_it_within_3_cycles(tmp_path, rig_of):
    for attempt in range(3):
        rig = rig_of("tpdo2-stops", name=f"tpdo2-stops-{attempt}", force_missing_ms=None)
        done = stop_tpdo2_mid_session(rig)
        if done is not None:
            break
        rig.stop()
    assert done is not None, "the host stalled a process for 3 SYNCs in each of 3 tries"
    assert done["state"] == "aborted", done
    kinds = [e["kind"] for e in done["events"]]
    assert "force_missing" in kinds, kinds
    # On the bus: the SYNCs between the drive's last TPDO2 and the master's quick stop (controlword
    # 0x0002 to a drive, or the buckle released): the one it answered and at most 3 more.
    time.sleep(0.3)
    frames = rig.frames()
    last = max(i for i, (_, cob, _) in enumerate(frames) if cob == 0x280 + NODE)
    reaction = next((i for i, (_, cob, d) in enumerate(frames) if i > last and (
        (0x201 <= cob <= 0x203 and len(d) >= 2 and d[0] & 0x87 == 0x02) or (cob == 0x20A and len(d) >= 1 and d[0] & 1 == 0))), None)
    assert reaction is not None, "no quick stop and no buckle release on the bus after the last TPDO2"
    syncs = sum(1 for _, cob, _ in frames[last:reaction] if cob == 0x080)
    assert syncs <= 4, f"{syncs} SYNC between the last TPDO2 and the quick stop"
