"""What a CANopen trace of the robot's bus must show, read from can-utils' `candump -L` output.

The expectations (COB-IDs, the boot's SDO writes, transmission type 1, heartbeat periods) come
from docs/can.md, written out here rather than taken from the code. check_vcan.py applies them
to what the qemu guest recorded. Every check prints its line and failed ones are collected in
`failures`.
"""
import re
import statistics

DRIVES = (1, 2, 3)
IO_NODE = 10
NODES = DRIVES + (IO_NODE,)
SYNC = 0x080
HEARTBEAT_MS = 100  # 0x1017 of every node (docs/can.md)
CONSUMER_MS = 3 * HEARTBEAT_MS
ENETDOWN = 100
MASTER_NODE = 0x7F
MASTER_HEARTBEAT_MS = 50
MASTER_CONSUMER_MS = 150  # docs/can.md; the emulated run sets its own (--master-consumer-ms)
EMCY_HEARTBEAT = 0x8130
# The emulated node wakes late when the emulator stalls its vCPU (its reaction lines show the
# decision 0-25 ms after the deadline on a host at load 10, and its frames a few ms later):
# allowed on top of the design bound, or the lateness its own heartbeats show, if larger.
EMULATION_LATENESS_MS = 50
MARK = 0x7F0  # guest.sh marks moments in the trace with a frame on this unused id

failures = []


def check(ok, what):
    print(("  ok    " if ok else "  FAIL  ") + what)
    if not ok:
        failures.append(what)
    return ok


LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#(R|[0-9A-F]*)$")


class Frame:
    __slots__ = ("t", "id", "ext", "rtr", "data")

    def __init__(self, t, cob, ext, rtr, data):
        self.t, self.id, self.ext, self.rtr, self.data = t, cob, ext, rtr, data

    def std(self, cob=None):
        return not self.ext and not self.rtr and (cob is None or self.id == cob)


def read_candump(path):
    frames = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        m = LINE.match(line)
        if not m:
            raise SystemExit(f"{path}:{n}: not a candump -L line: {line!r}")
        ext = len(m.group(3)) == 8
        rtr = m.group(4) == "R"
        data = b"" if rtr else bytes.fromhex(m.group(4))
        frames.append(Frame(float(m.group(1)), int(m.group(3), 16), ext, rtr, data))
    # candump writes frames in the order its socket got them; two frames that entered the
    # stack on different CPUs (a request and its answer) can arrive swapped by microseconds.
    # The kernel's receive timestamps give the order on the bus.
    frames.sort(key=lambda f: f.t)
    return frames


def u32(x):
    return x.to_bytes(4, "little")


def pdo(comm, cob, entries):
    """The SDO writes that map one PDO (docs/can.md): disable, clear, map, count, type 1, enable."""
    mapping = comm + 0x200
    w = [(comm, 1, u32(cob | 0x80000000)), (mapping, 0, b"\x00")]
    w += [(mapping, i + 1, u32(e)) for i, e in enumerate(entries)]
    w += [(mapping, 0, bytes([len(entries)])), (comm, 2, b"\x01"), (comm, 1, u32(cob))]
    return w


def i16(x):
    return x.to_bytes(2, "little", signed=True)


def expected_sdo(node, rate_hz):
    """The downloads (index, sub, data) in boot order, as docs/can.md's "What the master checks"
    lists them; the uploads the master makes between them are checked by required_uploads."""
    seq = [(0x1017, 0, HEARTBEAT_MS.to_bytes(2, "little"))]
    if node in DRIVES:
        # The PDOs a drive ships on that the master does not use (ankle-sim's: RPDO2, TPDO3,
        # TPDO4) are switched off, COB-ID kept, bit 31 set.
        seq += [(0x1401, 1, u32(0x80000300 + node)), (0x1802, 1, u32(0x80000380 + node)),
                (0x1803, 1, u32(0x80000480 + node))]
        seq += pdo(0x1400, 0x200 + node, [0x60400010, 0x607A0020])
        seq += pdo(0x1800, 0x180 + node, [0x60410010, 0x60640020])
        seq += pdo(0x1801, 0x280 + node, [0x21000010, 0x606C0020, 0x60770010])
        period_us = round(1e6 / rate_hz)
        whole_ms = period_us % 1000 == 0
        seq += [(0x6060, 0, b"\x08")]
        # CiA 402 homing as the shipped description gives it (docs/can.md, "Homing"): method 37
        # (the current position, absolute encoders), 5 mm/s to the switch and 1 mm/s to zero,
        # 50 mm/s², offset 0, in the drive's µm.
        seq += [(0x6098, 0, bytes([37])), (0x6099, 1, u32(5000)), (0x6099, 2, u32(1000)),
                (0x609A, 0, u32(50000)), (0x607C, 0, u32(0))]
        seq += [(0x1006, 0, u32(period_us)),
                (0x60C2, 2, bytes([(-3 if whole_ms else -4) & 0xFF])),
                (0x60C2, 1, bytes([period_us // 1000 if whole_ms else round(period_us / 100)]))]
    else:
        seq += pdo(0x1400, 0x200 + node, [0x62000108])
        seq += pdo(0x1800, 0x180 + node, [0x60000108])
    # The node consumes the master's heartbeat and protects itself without it: 0x1016:01 =
    # node 0x7F, 150 ms; communication error -> pre-operational; drives quick-stop (0x6007 = 3,
    # 0x605A = 2), the I/O node's buckle output takes its error value 0 (released).
    seq += [(0x1016, 1, u32(MASTER_NODE << 16 | MASTER_CONSUMER_MS)), (0x1029, 1, b"\x00")]
    if node in DRIVES:
        seq += [(0x6007, 0, i16(3)), (0x605A, 0, i16(2))]
    else:
        seq += [(0x6206, 1, b"\x01"), (0x6207, 1, b"\x00")]
    return seq


def required_uploads(node):
    """What the master must read before it starts a node: the device type and identity, a
    drive's supported modes and mode display, every mapping and COB-ID it wrote, read back."""
    up = [(0x1000, 0), (0x1018, 1)]
    pdos = [(0x1400, 2), (0x1800, 2), (0x1801, 2)] if node in DRIVES else [(0x1400, 1), (0x1800, 1)]
    if node in DRIVES:
        up += [(0x6502, 0), (0x6061, 0), (0x1401, 1), (0x1802, 1), (0x1803, 1)]
    for comm, count in pdos:
        up += [(comm + 0x200, 0)] + [(comm + 0x200, k) for k in range(1, count + 1)] + [(comm, 1)]
    return up


def check_boot(frames, rate_hz):
    """NMT reset, boot-up, the SDO sequence (each answered before the next), NMT start and an
    operational heartbeat, node after node."""
    i = 0
    bad = []
    # First, before any reset, the master asks each node for what it kept from before this
    # master (error register 0x1001, and 0x1003:01 when it is not 0).
    first_reset = next((k for k, f in enumerate(frames) if f.std(0x000) and f.data[:1] == b"\x82"), None)
    if first_reset is None:
        check(False, "boot: an NMT reset communication")
        return 0
    for node in NODES:
        asked = [f.data for f in frames[:first_reset] if f.std(0x600 + node)]
        answered = [f.data for f in frames[:first_reset] if f.std(0x580 + node)]
        if not asked or asked[0][:4] != bytes([0x40, 0x01, 0x10, 0x00]) or not answered:
            bad.append(f"node {node}: no answered upload of 0x1001 before the resets")
    for node in NODES:
        def find(pred, start):
            for k in range(start, len(frames)):
                if pred(frames[k]):
                    return k
            return None
        k = find(lambda f: f.std(0x000) and f.data == bytes([0x82, node]), i)
        if k is None:
            bad.append(f"node {node}: no NMT reset communication")
            break
        k = find(lambda f: f.std(0x700 + node) and f.data == b"\x00", k + 1)
        if k is None:
            bad.append(f"node {node}: no boot-up after the reset")
            break
        requests = []
        j = k + 1
        while j < len(frames):
            f = frames[j]
            if f.std(0x000) and f.data == bytes([0x01, node]):
                break
            if f.std(0x600 + node):
                r = find(lambda g: g.std(0x580 + node), j + 1)
                nxt = find(lambda g: g.std(0x600 + node), j + 1)
                if r is None or (nxt is not None and nxt < r):
                    bad.append(f"node {node}: SDO request {f.data.hex()} not answered before the next")
                elif r is not None and frames[r].data[0] == 0x80:
                    bad.append(f"node {node}: SDO abort {frames[r].data.hex()}")
                requests.append(f.data)
            j += 1
        got, uploads = [], set()
        for d in requests:
            if d[0] & 0xE0 == 0x60:
                continue  # a segment of a segmented upload (0x1008 and the like): no object
            index, sub = int.from_bytes(d[1:3], "little"), d[3]
            if d[0] == 0x40:
                uploads.add((index, sub))
            else:
                size = 4 - ((d[0] >> 2) & 3)
                got.append((index, sub, bytes(d[4:4 + size])))
        want = expected_sdo(node, rate_hz)
        if got != want:
            bad.append(f"node {node}: SDO downloads {fmt_sdo(got)} != expected {fmt_sdo(want)}")
        unread = [f"{i:04X}:{s_}" for i, s_ in required_uploads(node) if (i, s_) not in uploads]
        if unread:
            bad.append(f"node {node}: not read before the start: {', '.join(unread)}")
        if j >= len(frames):
            bad.append(f"node {node}: no NMT start")
            break
        k = find(lambda f: f.std(0x700 + node) and f.data == b"\x05", j + 1)
        if k is None:
            bad.append(f"node {node}: no operational heartbeat after NMT start")
            break
        print(f"        node {node}: {len(got)} SDO downloads and {len(uploads)} uploads as docs/can.md "
              f"lists, operational at "
              f"{frames[k].t - frames[0].t:.2f} s")
        i = k
    check(not bad, "boot: NMT, boot-up, SDO sequence, start, for nodes 1, 2, 3, 10"
          + ("" if not bad else ": " + "; ".join(bad[:4])))
    return i


def fmt_sdo(seq):
    return "[" + ", ".join(f"{i:04X}:{s}" + ("" if d is None else "=" + d.hex()) for i, s, d in seq) + "]"


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


def check_cyclic(frames, rate_hz, label, loop_cycles=None, cut=False):
    """SYNC rate; per SYNC one RPDO1 to each node before it and one TPDO1 (and TPDO2 from the
    drives) answering it; the nodes' heartbeats. `cut`: the trace ends in the middle of the
    traffic (the last SYNCs' answers may lie beyond it)."""
    syncs = [k for k, f in enumerate(frames) if f.std(SYNC) and not f.data]
    if not check(len(syncs) > 2 * rate_hz, f"{label}: {len(syncs)} SYNCs (over 2 s of cycles)"):
        return
    t = [frames[k].t for k in syncs]
    gaps = [b - a for a, b in zip(t, t[1:])]
    period = 1.0 / rate_hz
    rate = (len(t) - 1) / (t[-1] - t[0])
    median = statistics.median(gaps)
    print(f"        SYNC interval median {median * 1e3:.2f} ms, p1 {pct(gaps, 0.01) * 1e3:.2f}, "
          f"p99 {pct(gaps, 0.99) * 1e3:.2f}, max {max(gaps) * 1e3:.1f} ms; mean rate {rate:.1f} Hz")
    check(abs(median - period) < 0.1 * period,
          f"{label}: median SYNC interval {median * 1e3:.2f} ms within 10 % of {period * 1e3:.0f} ms")
    # A wake-up later than a whole period skips the cycles it missed (the loop never bursts to
    # catch up): under emulation the mean rate falls below the nominal one, never above it.
    check(0.7 * rate_hz <= rate <= 1.01 * rate_hz,
          f"{label}: mean SYNC rate {rate:.1f} Hz within 70..101 % of {rate_hz:g} Hz")
    if loop_cycles is not None:
        check(len(syncs) == loop_cycles,
              f"{label}: one SYNC on the bus per loop cycle ({len(syncs)} for {loop_cycles} cycles)")

    # The master sends each node's RPDO1, then SYNC, every cycle.
    rpdo_bad = 0
    for a, b in zip(syncs, syncs[1:]):
        ids = [f.id for f in frames[a + 1:b] if f.std() and 0x200 < f.id <= 0x20A]
        if sorted(ids) != sorted(0x200 + n for n in NODES):
            rpdo_bad += 1
    check(rpdo_bad == 0, f"{label}: one RPDO1 to each node before every SYNC ({rpdo_bad} cycles without)")

    # Each SYNC is answered once by each TPDO (transmission type 1), in order, after it.
    first, last_t = syncs[0], frames[syncs[-1]].t
    for cob_base, nodes, name in ((0x180, NODES, "TPDO1"), (0x280, DRIVES, "TPDO2")):
        for n in nodes:
            answers = [f.t for f in frames[first:] if f.std(cob_base + n)]
            lags = [a - s for a, s in zip(answers, t)]
            count_ok = len(answers) == len(t) or (cut and 0 <= len(t) - len(answers) <= 2)
            ok = count_ok and all(x >= 0 for x in lags)
            detail = ""
            if lags:
                detail = f", lag median {statistics.median(lags) * 1e3:.2f} ms, max {max(lags) * 1e3:.1f} ms"
            check(ok, f"{label}: node {n} {name} once per SYNC, after it "
                      f"({len(answers)} for {len(t)} SYNCs{detail})")

    # The master's heartbeat, from the loop (docs/can.md: 50 ms); a gap of the consumer time
    # would have stopped the nodes.
    t0, t1 = frames[first].t, last_t
    beats = [f.t for f in frames if f.std(0x700 + MASTER_NODE) and f.data == b"\x05" and t0 <= f.t <= t1]
    if check(len(beats) >= 3, f"{label}: the master's heartbeat 0x77F while cycling ({len(beats)})"):
        g = [b - a for a, b in zip(beats, beats[1:])]
        med = statistics.median(g) * 1e3
        check(abs(med - MASTER_HEARTBEAT_MS) < 0.15 * MASTER_HEARTBEAT_MS and max(g) * 1e3 < MASTER_CONSUMER_MS,
              f"{label}: master heartbeat every {med:.0f} ms (max {max(g) * 1e3:.0f} ms < {MASTER_CONSUMER_MS} ms)")
    # Heartbeats of every node while cycling, at the producer period (docs/can.md: 100 ms).
    for n in NODES:
        beats = [f.t for f in frames if f.std(0x700 + n) and f.data == b"\x05" and t0 <= f.t <= t1]
        if not check(len(beats) >= 3, f"{label}: node {n} heartbeats while cycling ({len(beats)})"):
            continue
        g = [b - a for a, b in zip(beats, beats[1:])]
        med = statistics.median(g) * 1e3
        check(abs(med - HEARTBEAT_MS) < 0.15 * HEARTBEAT_MS and max(g) * 1e3 < CONSUMER_MS,
              f"{label}: node {n} heartbeat every {med:.0f} ms (max {max(g) * 1e3:.0f} ms < {CONSUMER_MS} ms)")


def check_silence(frames, down_mark, up_mark, label, at_least_s):
    """Between the mark sent just before `ip link set vcan0 down` and the one sent once it is
    up again, the bus is silent for at least `at_least_s` (what the guest waited with the link
    down): nothing can be sent on a down interface. (Both commands take a while under
    emulation, so frames may still come right after the first mark and right before the
    second.)"""
    t = [down_mark] + [f.t for f in frames if down_mark < f.t < up_mark] + [up_mark]
    gap, start = max((b - a, a) for a, b in zip(t, t[1:]))
    check(gap >= at_least_s,
          f"{label}: the bus was silent for {gap:.2f} s from {(start - down_mark) * 1e3:.0f} ms after "
          f"the mark (at least {at_least_s} s)")


def master_ids():
    ids = set()
    for n in NODES:
        ids |= {0x080 + n, 0x180 + n, 0x580 + n, 0x700 + n}
    ids |= {0x280 + n for n in DRIVES}
    return ids
