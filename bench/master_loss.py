#!/usr/bin/env python3
"""Master-loss reaction time (docs/can.md, "When the master is gone"): `kill -9` of the
master mid-motion, N times, measured on the simulator's own candump trace. Each run: a fresh `ankle-sim --bus udp:... --can-log`
and `ankled run --can udp:...` on a paper-preset session; once the legs move, SIGKILL; then
from the trace, per drive, the first EMCY 0x8130 (it carries the statusword after the drive's
reaction: quick stop active) and the I/O node's (its outputs: buckle released).

Reported, min / median / max over the kills:
  - kill -> every drive quick-stopping: the last drive's EMCY minus the time of the kill (the
    wall clock just before kill(2), the clock the trace is stamped with);
  - last heartbeat -> every drive quick-stopping: the same from the master's last 0x77F frame
    the simulator received (the consumer time, 150 ms, plus the simulator's latency);
  - kill -> buckle released (the I/O node's EMCY).
The first depends on where in its 50 ms period the heartbeat was when the kill came: between
100 and 150 ms plus latency.

  bench/master_loss.py [--kills 20] [--build build]     (loopback only; after scripts/build.sh)
Runs itself inside a private network namespace (scripts/netns.sh) unless ANKLE_IN_NETNS=1.
"""
import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINE = re.compile(r"\((\d+\.\d+)\) \S+ ([0-9A-F]{3})#([0-9A-F]*)")
DRIVES = (0x081, 0x082, 0x083)
IO = 0x08A


def read_trace(path):
    out = []
    with open(path) as f:
        for line in f:
            m = LINE.match(line)
            if m:
                out.append((float(m[1]), int(m[2], 16), bytes.fromhex(m[3])))
    return out


def one_kill(build, port, tmp, settle_s):
    trace = os.path.join(tmp, f"sim-{port}.log")
    sim = subprocess.Popen([os.path.join(build, "bin/ankle-sim"), "--bus", f"udp:127.0.0.1:{port}",
                            "--can-log", trace], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.2)
        run = subprocess.Popen([os.path.join(build, "bin/ankled"), "run", "--no-dds", "--can",
                                f"udp:127.0.0.1:{port}", "--preset", "paper"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(settle_s)  # booted, homed, on its way along the plan
        killed_at = time.time()
        run.send_signal(signal.SIGKILL)
        run.wait()
        time.sleep(0.4)
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=10)
    records = read_trace(trace)
    emcy = {}
    for t, cob, data in records:
        if cob in DRIVES + (IO,) and len(data) == 8 and data[:2] == b"\x30\x81":
            emcy.setdefault(cob, (t, data))
    if set(emcy) != set(DRIVES + (IO,)):
        raise RuntimeError(f"port {port}: EMCY 0x8130 only from {sorted(map(hex, emcy))}")
    for cob in DRIVES:
        sw = emcy[cob][1][3] | emcy[cob][1][4] << 8
        if sw & 0x6F != 0x07:
            raise RuntimeError(f"port {port}: drive {cob - 0x80} statusword {sw:#06x}, not quick stop")
    if emcy[IO][1][3] & 1:
        raise RuntimeError(f"port {port}: the buckle output was not dropped")
    first = min(t for t, _ in emcy.values())
    last_hb = max(t for t, cob, _ in records if cob == 0x77F and t < first)
    moving = max(abs(int.from_bytes(d[2:6], "little", signed=True))
                 for t, cob, d in records if 0x281 <= cob <= 0x283 and killed_at - 0.1 < t < killed_at)
    if moving < 500:
        raise RuntimeError(f"port {port}: not in motion at the kill ({moving} um/s)")
    all_drives = max(emcy[c][0] for c in DRIVES)
    os.remove(trace)
    return all_drives - killed_at, all_drives - last_hb, emcy[IO][0] - killed_at, moving


def summary(name, values_s):
    ms = sorted(v * 1e3 for v in values_s)
    return f"| {name} | {ms[0]:.1f} | {statistics.median(ms):.1f} | {ms[-1]:.1f} |"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--settle-s", type=float, default=3.0, help="from the start of ankled run to the kill")
    a = ap.parse_args()
    if os.environ.get("ANKLE_IN_NETNS") != "1":
        os.execvpe(os.path.join(ROOT, "scripts/netns.sh"), [os.path.join(ROOT, "scripts/netns.sh"),
                   sys.executable, *sys.argv], dict(os.environ, ANKLE_IN_NETNS="1"))
    tmp = tempfile.mkdtemp(prefix="master-loss-")
    kill_all, hb_all, kill_buckle = [], [], []
    for k in range(a.kills):
        port = 41000 + 8 * k
        r = one_kill(a.build, port, tmp, a.settle_s)
        kill_all.append(r[0])
        hb_all.append(r[1])
        kill_buckle.append(r[2])
        print(f"kill {k + 1:2d}: every drive quick-stopping {r[0] * 1e3:6.1f} ms after the kill, "
              f"{r[1] * 1e3:6.1f} ms after the last heartbeat; buckle released {r[2] * 1e3:6.1f} ms "
              f"after the kill (fastest leg {r[3] / 1e3:.1f} mm/s)", flush=True)
    print(f"\n{a.kills} kills of ankled mid-motion (ms)\n")
    print("| interval | min | median | max |\n|---|---|---|---|")
    print(summary("kill → every drive quick-stopping", kill_all))
    print(summary("last master heartbeat → every drive quick-stopping", hb_all))
    print(summary("kill → buckle released", kill_buckle))
    os.rmdir(tmp)


if __name__ == "__main__":
    main()
