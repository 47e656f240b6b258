"""Load for the adversarial HTTP tests (test_adversarial_http.py), run as its own process so
that the measuring test process is not slowed by it. Bounded in connections and time; prints
one JSON summary line at the end.

  load_gen.py slowloris --port P --connections 200 --seconds 8 [--source 127.0.0.2 | --spread]
                        [--drip-s 0.5] [--byte]
      Holds `connections` connections that send a request header one line every `drip-s`
      seconds (--byte: one byte) and never finish it; reopens those the server closes (as
      slowloris tools do) at the next drip. --spread gives every connection its own loopback
      source address (127.0.1.x, 127.0.2.x, ...); --source takes a comma-separated list, the
      connections spread evenly over it.
  load_gen.py bodies --port P --connections 155 --source 127.0.0.2,...,127.0.0.6 [--drip-s 1]
      The same with whole headers of `POST /api/v1/auth/login` announcing a 100 000-byte body,
      of which one byte goes out at each drip.
  load_gen.py flood --port P --threads 24 --seconds 8
      Unauthenticated requests as fast as they are answered, half on keep-alive connections,
      half on a new connection each: health, device (401), a static file, a preview (401), a
      missing file.
"""
import argparse
import json
import resource
import selectors
import socket
import sys
import threading
import time

HOST = "127.0.0.1"


def hold(args, opening, drip):
    """Holds `args.connections` connections: each sends `opening`, then `drip` every
    `args.drip_s` seconds; one the server closes is reopened at the next drip."""
    deadline = time.monotonic() + args.seconds
    n = args.connections
    given = args.source.split(",")
    sources = [f"127.{1 + i // 250}.{1 + i % 250}.1" if args.spread else given[i % len(given)]
               for i in range(n)]
    socks = [None] * n
    index = {}  # socket -> its place in socks
    selector = selectors.DefaultSelector()  # select() stops at descriptor 1024
    stats = {"opened": 0, "closed_by_server": 0, "refused_503": 0, "connect_errors": 0, "max_open": 0}

    def close(i):
        s = socks[i]
        selector.unregister(s)
        del index[s]
        s.close()
        socks[i] = None

    def open_one(i):
        s = socket.socket()
        s.settimeout(1.0)
        try:
            s.bind((sources[i], 0))
            s.connect((HOST, args.port))
            s.sendall(opening)
            s.setblocking(False)
        except OSError:
            stats["connect_errors"] += 1
            s.close()
            return
        socks[i] = s
        index[s] = i
        selector.register(s, selectors.EVENT_READ)
        stats["opened"] += 1

    for i in range(n):
        open_one(i)
    next_drip = time.monotonic() + args.drip_s
    while time.monotonic() < deadline:
        stats["max_open"] = max(stats["max_open"], len(index))
        if not index:
            time.sleep(0.05)
        for key, _ in selector.select(0.05) if index else []:
            i = index[key.fileobj]
            try:
                data = key.fileobj.recv(4096)
            except OSError:
                data = b""
            if data.startswith(b"HTTP/1.1 503"):
                stats["refused_503"] += 1
            stats["closed_by_server"] += 1
            close(i)
        if time.monotonic() >= next_drip:
            next_drip = time.monotonic() + args.drip_s
            for i in range(n):
                if socks[i] is None:
                    open_one(i)
                    continue
                try:
                    socks[i].send(drip)
                except OSError:
                    stats["closed_by_server"] += 1
                    close(i)
    for i in range(n):
        if socks[i] is not None:
            close(i)
    print(json.dumps(stats), flush=True)


def slowloris(args):
    hold(args, b"GET /index.html HTTP/1.1\r\nHost: x\r\n", b"X" if args.byte else b"X-Slow: a\r\n")


def bodies(args):
    hold(args, b"POST /api/v1/auth/login HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
               b"Content-Length: 100000\r\n\r\n{", b" ")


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
    p.add_argument("mode", choices=["slowloris", "bodies", "flood"])
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--connections", type=int, default=200)
    p.add_argument("--source", default="127.0.0.2")
    p.add_argument("--spread", action="store_true")
    p.add_argument("--drip-s", type=float, default=0.5)
    p.add_argument("--byte", action="store_true")
    p.add_argument("--threads", type=int, default=24)
    args = p.parse_args()
    args.seconds = min(args.seconds, 60.0)  # bounded whatever the caller asks
    args.connections = min(args.connections, 1000)
    # A thousand sockets and the few of Python's own exceed the usual soft limit of 1024.
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    wanted = args.connections + 64
    if soft < wanted:
        reachable = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
        resource.setrlimit(resource.RLIMIT_NOFILE, (reachable, hard))
    {"slowloris": slowloris, "bodies": bodies, "flood": flood}[args.mode](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
