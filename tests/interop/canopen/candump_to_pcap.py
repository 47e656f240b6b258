#!/usr/bin/env python3
"""A candump log (`(1700000000.123456) can0 181#2700E8030000`, as ankle-sim's --can-log and
can-utils write it) as a pcap file of link type LINKTYPE_CAN_SOCKETCAN (227), which Wireshark
and tshark read with their SocketCAN dissector. Each record: the CAN id with its flags (EFF
0x80000000, RTR 0x40000000, ERR 0x20000000) in network byte order, the payload length, three
reserved bytes, then the payload.
    candump_to_pcap.py TRACE.log OUT.pcap"""
import re
import struct
import sys

LINKTYPE_CAN_SOCKETCAN = 227
EFF, RTR, ERR = 0x80000000, 0x40000000, 0x20000000
LINE = re.compile(r"^\((\d+)\.(\d{6})\) \S+ ([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#(R\d?|[0-9A-Fa-f]*)$")


def record(line):
    """(seconds, microseconds, packet bytes) of one candump line; None for a line that is none."""
    m = LINE.match(line.strip())
    if not m:
        return None
    ident = int(m[3], 16)
    if len(m[3]) == 8:  # candump writes extended and error frames with 8 digits
        ident = ident if ident & ERR else ident | EFF
    if m[4].startswith("R"):
        ident |= RTR
        payload = b""
        length = int(m[4][1:] or 0)
    else:
        if len(m[4]) % 2:
            raise ValueError(f"odd number of data digits: {line.strip()}")
        payload = bytes.fromhex(m[4])
        length = len(payload)
    if length > 8:
        raise ValueError(f"a classic CAN frame has at most 8 bytes: {line.strip()}")
    return int(m[1]), int(m[2]), struct.pack(">IB3x", ident, length) + payload


def convert(lines, out):
    """Writes the pcap of `lines` to the binary file `out`; the number of frames."""
    out.write(struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, LINKTYPE_CAN_SOCKETCAN))
    n = 0
    for line in lines:
        r = record(line)
        if r is None:
            if line.strip():
                raise ValueError(f"not a candump record: {line.strip()}")
            continue
        s, us, packet = r
        out.write(struct.pack("<IIII", s, us, len(packet), len(packet)) + packet)
        n += 1
    return n


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[1]) as src, open(argv[2], "wb") as out:
        n = convert(src, out)
    print(f"candump_to_pcap: {n} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
