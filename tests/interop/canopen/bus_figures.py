#!/usr/bin/env python3
"""Figures of a session's bus from its candump trace (bench/README.md): the master's boot time,
from its first frame (an NMT command or SDO request) to the operational heartbeat of the last
node it started, and the measured bus load at 1 Mbit/s over the cyclic part (first to last SYNC)
and its busiest second, with docs/can.md's worst-case frame lengths (8n + 47 + floor((34 + 8n -
1) / 4) bits for n data bytes, inter-frame space included).
    bus_figures.py TRACE.log"""
import sys

from peers import read_trace

BITRATE = 1_000_000


def frame_bits(n):
    return 8 * n + 47 + (34 + 8 * n - 1) // 4


def figures(frames):
    """{'boot_s', 'load', 'peak_load', 'sync_hz'} of a trace's frames [(t, id, data)]."""
    syncs = [t for t, cob, _ in frames if cob == 0x080]
    if len(syncs) < 2:
        raise ValueError("no cyclic part (fewer than 2 SYNC) in the trace")
    first_master = next(t for t, cob, _ in frames if cob == 0x000 or 0x601 <= cob <= 0x67F)
    starts = [(i, d[1]) for i, (t, cob, d) in enumerate(frames) if cob == 0x000 and len(d) == 2 and d[0] == 0x01 and t < syncs[0]]
    if not starts:
        raise ValueError("no NMT start before the first SYNC")
    i, node = starts[-1]
    operational = next(t for t, cob, d in frames[i:] if cob == 0x700 + node and d[:1] == b"\x05")
    cyclic = [(t, len(d)) for t, cob, d in frames if syncs[0] <= t <= syncs[-1]]
    duration = syncs[-1] - syncs[0]
    load = sum(frame_bits(n) for _, n in cyclic) / duration / BITRATE
    peak, j, window = 0.0, 0, 0
    for k, (t, n) in enumerate(cyclic):
        window += frame_bits(n)
        while cyclic[j][0] < t - 1.0:
            window -= frame_bits(cyclic[j][1])
            j += 1
        if t - syncs[0] >= 1.0:
            peak = max(peak, window / BITRATE)
    return {"boot_s": operational - first_master, "load": load, "peak_load": peak or load,
            "sync_hz": (len(syncs) - 1) / duration}


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    f = figures(read_trace(argv[1]))
    print(f"boot {f['boot_s']:.3f} s, bus load {100 * f['load']:.1f} % (busiest second "
          f"{100 * f['peak_load']:.1f} %) at {f['sync_hz']:.0f} SYNC/s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
