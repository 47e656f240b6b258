"""Load for the adversarial HTTP tests (test_adversarial_http.py), run as its own process so
that the measuring test process is not slowed by it. Bounded in connections and time; prints
one JSON summary line at the end.

  load_gen.py slowloris --port P --connections 200 --seconds 8 [--source 127.0.0.2 | --spread]
      Holds `connections` connections that send a request header one line every 0.5 s and
      never finish it; reopens those the server closes (as slowloris tools do). --spread gives
      every connection its own loopback source address (127.0.1.x, 127.0.2.x, ...).
  load_gen.py flood --port P --threads 24 --seconds 8
      Unauthenticated requests as fast as they are answered, half on keep-alive connections,
      half on a new connection each: health, device (401), a static file, a preview (401), a
      missing file.
"""
import argparse
import json
import select
import socket
import sys
import threading
import time

HOST = "127.0.0.1"


def slowloris(args):
    deadline = time.monotonic() + args.seconds
    n = args.connections
    sources = [f"127.{1 + i // 250}.{1 + i % 250}.1" if args.spread else args.source for i in range(n)]
    socks = [None] * n
    stats = {"opened": 0, "closed_by_server": 0, "refused_503": 0, "connect_errors": 0, "max_open": 0}

    def open_one(i):
        s = socket.socket()
        s.settimeout(1.0)
        try:
            s.bind((sources[i], 0))
            s.connect((HOST, args.port))
            s.sendall(b"GET /index.html HTTP/1.1\r\nHost: x\r\n")
            s.setblocking(False)
            socks[i] = s
            stats["opened"] += 1
        except OSError:
            stats["connect_errors"] += 1
            s.close()
            socks[i] = None

    for i in range(n):
        open_one(i)
    next_drip = time.monotonic() + 0.5
    while time.monotonic() < deadline:
        live = [s for s in socks if s is not None]
        stats["max_open"] = max(stats["max_open"], len(live))
        readable, _, _ = select.select(live, [], [], 0.05) if live else ([], [], [])
        for s in readable:
            i = socks.index(s)
            try:
                data = s.recv(4096)
            except OSError:
                data = b""
            if data.startswith(b"HTTP/1.1 503"):
                stats["refused_503"] += 1
            stats["closed_by_server"] += 1
            s.close()
            socks[i] = None
        if time.monotonic() >= next_drip:
            next_drip = time.monotonic() + 0.5
            for i, s in enumerate(socks):
                if s is None:
                    open_one(i)
                    continue
                try:
                    s.send(b"X-Slow: a\r\n")
                except OSError:
                    stats["closed_by_server"] += 1
                    s.close()
                    socks[i] = None
    for s in socks:
        if s is not None:
            s.close()
    print(json.dumps(stats), flush=True)


REQUESTS = [
    b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n",
    b"GET /api/v1/device HTTP/1.1\r\nHost: x\r\n\r\n",
    b"GET /index.html HTTP/1.1\r\nHost: x\r\n\r\n",
    b"POST /api/v1/plans/preview HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
    b"Content-Length: 2\r\n\r\n{}",
    b"GET /no-such-file HTTP/1.1\r\nHost: x\r\n\r\n",
]


def read_response(s, buf):
    """One response from `s` (buf holds bytes already read); returns (status, rest)."""
    while b"\r\n\r\n" not in buf:
        chunk = s.recv(65536)
        if not chunk:
            raise ConnectionError("closed")
        buf += chunk
    head, _, rest = buf.partition(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    length = 0
    for line in head.split(b"\r\n")[1:]:
        k, _, v = line.partition(b":")
        if k.strip().lower() == b"content-length":
            length = int(v.strip())
    while len(rest) < length:
        chunk = s.recv(65536)
        if not chunk:
            raise ConnectionError("closed")
        rest += chunk
    return status, rest[length:]


def flood(args):
    deadline = time.monotonic() + args.seconds
    lock = threading.Lock()
    stats = {"responses": 0, "errors": 0, "by_status": {}}

    def worker(k):
        keep_alive = k % 2 == 0
        s, buf, i = None, b"", k
        while time.monotonic() < deadline:
            try:
                if s is None:
                    s = socket.create_connection((HOST, args.port), timeout=5)
                    buf = b""
                s.sendall(REQUESTS[i % len(REQUESTS)])
                i += 1
                status, buf = read_response(s, buf)
                with lock:
                    stats["responses"] += 1
                    stats["by_status"][status] = stats["by_status"].get(status, 0) + 1
                if not keep_alive:
                    s.close()
                    s = None
            except OSError:
                with lock:
                    stats["errors"] += 1
                if s is not None:
                    s.close()
                s = None
        if s is not None:
            s.close()

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(args.threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print(json.dumps(stats), flush=True)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["slowloris", "flood"])
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--connections", type=int, default=200)
    p.add_argument("--source", default="127.0.0.2")
    p.add_argument("--spread", action="store_true")
    p.add_argument("--threads", type=int, default=24)
    args = p.parse_args()
    args.seconds = min(args.seconds, 60.0)  # bounded whatever the caller asks
    args.connections = min(args.connections, 1000)
    (slowloris if args.mode == "slowloris" else flood)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
