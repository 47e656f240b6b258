"""Process helpers for the node-canopen tests (docs/can.md, "Independent peers"): a free udp: bus,
ankle-sim on it, the node-canopen peers (node), ankled with a config on the bus, candump traces.
Everything runs on 127.0.0.1 inside the private network namespace of scripts/netns.sh."""
import os
import random
import re
import signal
import socket
import subprocess
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "../../.."))
ANKLE_SIM = os.environ.get("ANKLE_SIM_BIN", os.path.join(ROOT, "build/bin/ankle-sim"))
ANKLED = os.environ.get("ANKLED_BIN", os.path.join(ROOT, "build/bin/ankled"))
NODE = os.environ.get("NODE_BIN", "node")
# On these 2-core VMs a loaded guest loses a vCPU to its host for up to ~110 ms now and then:
# measured, a SCHED_FIFO 70 thread beside two busy loops woke 100 ms late 19 times in 30 s, and
# ankle-sim's own trace held 10 SYNCs in a row unanswered while ankled and the node-canopen drive
# ran on (docs/can.md, "Independent peers"). 250 ms is beyond that, with margin.
LOADED_BUS_TIMEOUT_MS = 250


def loaded_bus_settings(force_missing_ms=LOADED_BUS_TIMEOUT_MS, rate_hz=100):
    """ankled's [device] and [safety] settings for a bus shared by several processes (one of them
    node's event loop) on a loaded 2-core machine, for these tests only: the loop at 100 Hz, and
    the drives' feedback time-out and the load cells' window (3 cycles, 30 ms here) both raised to
    LOADED_BUS_TIMEOUT_MS, so that a host's stall of one process is not a safety stop. What is
    tested with them is what the master checks at boot and in homing, which no time-out takes
    part in. `force_missing_ms=None` keeps the 3 cycles, for the test that measures them
    (test_drives.py, whose rig is tried again only when the trace shows the stop was right)."""
    missing = f"force_missing_ms = {force_missing_ms}\n" if force_missing_ms else ""
    return (f"rate_hz = {rate_hz}\n[dds]\nenabled = false\n[safety]\n"
            f"feedback_timeout_ms = {LOADED_BUS_TIMEOUT_MS}.0\n" + missing)


CANDUMP_LINE = re.compile(r"\((\d+\.\d+)\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#(R|[0-9A-F]*)$")


def free_udp_bus():
    """A base port with the bus's 8 ports free (the udp: bus takes PORT .. PORT+7)."""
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


# The identity each kind of peer reports in 0x1018 (drive/dictionary.js; ankle-sim's EDS files),
# as the bus description must name it: the master refuses a node whose identity is not its own.
SIM_DRIVE_IDENTITY = (0x00A4C1E0, 0x00000192, 0x00010000, 0x0001FFFF)
SIM_IO_IDENTITY = (0x00A4C1E0, 0x00000191, 0x00010000, 0x0001FFFF)
NODE_CANOPEN_DRIVE_IDENTITY = (0x00000000, 0x0402C5B0, 0x00060201, 0x00060201)


def bus_description(node_canopen=()):
    """[[bus.node]] tables (docs/can.md) of the default device with the drives in `node_canopen`
    (node ids 1..3) the node-canopen drive: its identity, everything else as ankle-sim's."""
    def identity(t):
        return ("identity = { vendor_id = 0x%08X, product_code = 0x%08X, revision_min = 0x%08X, "
                "revision_max = 0x%08X }\n" % t)
    text = ""
    for leg in (1, 2, 3):
        text += (f'[[bus.node]]\nrole = "leg{leg}"\nnode_id = {leg}\n'
                 + identity(NODE_CANOPEN_DRIVE_IDENTITY if leg in node_canopen else SIM_DRIVE_IDENTITY))
    text += '[[bus.node]]\nrole = "strap_io"\nnode_id = 10\n' + identity(SIM_IO_IDENTITY)
    return text


def read_trace(path):
    """[(t, id, bytes)] of the standard data frames of a candump log."""
    out = []
    with open(path) as f:
        for line in f:
            if not line.endswith("\n"):
                break  # the writer is still writing this line: only whole lines count
            m = CANDUMP_LINE.match(line.strip())
            if m and len(m[3]) == 3 and m[4] != "R":
                out.append((float(m[1]), int(m[3], 16), bytes.fromhex(m[4])))
    return out


class Proc:
    """A child process with its output in a file, stopped with SIGTERM (then SIGKILL)."""

    def __init__(self, argv, out_path, env=None, stdin=False):
        self.out_path = out_path
        self.out = open(out_path, "w")
        self.proc = subprocess.Popen(argv, stdout=self.out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.PIPE if stdin else None, text=True,
                                     env=dict(os.environ, **(env or {})))

    def tell(self, line):
        """A line on the child's standard input (ankle-sim --inject-stdin: a fault applied now)."""
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def output(self):
        with open(self.out_path) as f:
            return f.read()

    def wait_output(self, text, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if text in self.output():
                return True
            if self.proc.poll() is not None:
                return text in self.output()
            time.sleep(0.02)
        return False

    def stop(self):
        if self.proc.stdin:
            self.proc.stdin.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self.out.close()


def start_sim(uri, tmp, *extra, can_log=None):
    """ankle-sim on the bus, taking faults on its standard input too (`Proc.tell`: the strap
    opened and closed on command, as a therapist's hands do on the product)."""
    # SCHED_FIFO 70 (ankle-sim's default), below the loop's 80, as tests/api runs it: a drive
    # answers each SYNC within its cycle, and the master counts a load cell missing after 3.
    argv = [ANKLE_SIM, "--bus", uri, "--inject-stdin", *extra]
    if can_log:
        argv += ["--can-log", can_log]
    p = Proc(argv, os.path.join(tmp, "sim.out"), stdin=True)
    time.sleep(0.2)  # it has bound its slot
    return p


def start_drive(uri, tmp, node, variant="conforming", name=None):
    """A node-canopen CiA 402 drive (drive/drive.js) as `node`, departing from the profile in the
    way `variant` names (drive/variants.js)."""
    # SCHED_FIFO 60 like a drive's firmware beside the loop (80) and ankle-sim (70), where the
    # test may set it (root, as CI): node's event loop otherwise misses SYNCs on a loaded machine.
    rt = ["chrt", "-f", "60"] if os.geteuid() == 0 else []
    p = Proc([*rt, NODE, os.path.join(HERE, "drive/drive.js"), "--bus", uri, "--node", str(node),
              "--variant", variant], os.path.join(tmp, name or f"drive{node}.out"))
    assert p.wait_output("ready", 10), p.output()
    return p
