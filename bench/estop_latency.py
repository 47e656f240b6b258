#!/usr/bin/python3
"""E-stop latency under slow sockets from the e-stop's own address (docs/security.md, "The
e-stop gets through"; bench/README.md). For each load (0, 150 and 1 000 header-less sockets
from 127.0.0.1 dripping one byte a second, tests/api/load_gen.py in its own process, which
raises its own descriptor limit), N e-stops on a new connection from 127.0.0.1, each after a
therapist's reset, and for each:
  - answered: from sending the request to its whole 200 response;
  - latched: from sending it to the control loop's first latched sample (its own wall-clock
    stamp, sample_unix_s, as a WebSocket subscriber to telemetry receives it).
Reported: p50 / p99 / max of each (of the e-stops answered 200), and the e-stops that were not,
by answer (there must be none).
The therapist's resets and the WebSocket come from 127.0.0.2, so that only the e-stop meets
the load's address.

  bench/estop_latency.py [--trials 200] [--slow 0,150,1000] [--build build]
(Debian's python3: python3-requests and python3-websocket, scripts/install-deps.sh.)
Loopback only; runs itself inside a private network namespace (scripts/netns.sh) unless
ANKLE_IN_NETNS=1.
"""
import argparse
import collections
import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import requests
import websocket

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LOAD_GEN = os.path.join(ROOT, "tests", "api", "load_gen.py")
PASSWORD = "bench-pass-1"
OBSERVER_SOURCE = "127.0.0.2"
ESTOP = (b"POST /api/v1/device/estop HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n"
         b"Connection: close\r\n\r\n")


def estop(port):
    """One e-stop on a new connection from 127.0.0.1: (status or None, seconds to the whole
    response, wall-clock time it was sent, what came back)."""
    with socket.socket() as s:
        s.settimeout(5.0)
        s.bind(("127.0.0.1", 0))
        s.connect(("127.0.0.1", port))
        t0, sent_unix = time.monotonic(), time.time()
        s.sendall(ESTOP)
        reply = b""
        try:
            while True:
                chunk = s.recv(4096)
                if not chunk:
                    break
                reply += chunk
        except (socket.timeout, ConnectionResetError):
            pass
        answered = time.monotonic() - t0
    m = re.match(rb"HTTP/1\.1 (\d{3})", reply)
    return (int(m.group(1)) if m else None), answered, sent_unix, reply


class Latches:
    """The first latched telemetry sample after each arm(), by the daemon's own clock."""

    def __init__(self, port, token):
        ticket = requests.post(f"http://127.0.0.1:{port}/api/v1/auth/ws-ticket", timeout=10,
                               headers={"Authorization": f"Bearer {token}"}).json()["ticket"]
        sock = socket.socket()
        sock.bind((OBSERVER_SOURCE, 0))
        sock.connect(("127.0.0.1", port))
        self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}/api/v1/ws?ticket={ticket}",
                                              timeout=10, socket=sock)
        self.ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "subscribe",
                                 "params": {"topics": ["telemetry"], "rate_hz": 100}}))
        self.cond = threading.Condition()
        self.at = None
        self.running = True
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        while self.running:
            try:
                msg = json.loads(self.ws.recv())
            except Exception:  # closed at the end
                return
            p = msg.get("params") or {}
            if msg.get("method") == "telemetry" and p.get("latched") is True:
                with self.cond:
                    if self.at is None:
                        self.at = p["sample_unix_s"]
                        self.cond.notify_all()

    def arm(self):
        with self.cond:
            self.at = None

    def wait(self, timeout):
        with self.cond:
            self.cond.wait_for(lambda: self.at is not None, timeout)
            return self.at

    def close(self):
        self.running = False
        self.ws.close()


class FromObserverSource(requests.adapters.HTTPAdapter):
    def init_poolmanager(self, *args, **kwargs):
        kwargs["source_address"] = (OBSERVER_SOURCE, 0)
        super().init_poolmanager(*args, **kwargs)


def unlatch(base, session):
    deadline = time.time() + 10
    while session.get(base + "/device", timeout=10).json()["latched"]:
        session.post(base + "/device/reset", timeout=10)
        if time.time() > deadline:
            raise RuntimeError("the e-stop could not be reset")
        time.sleep(0.02)
    time.sleep(0.03)  # telemetry has caught up: the next latched sample is a new one


def percentiles(values):
    """'p50 / p99 / max ms' of `values` (seconds)."""
    if not values:
        return "—"
    ms = sorted(v * 1000 for v in values)
    p99 = statistics.quantiles(ms, n=100, method="inclusive")[98] if len(ms) > 1 else ms[0]
    return f"{statistics.median(ms):.1f} / {p99:.1f} / {ms[-1]:.1f} ms"


def scenario(port, base, session, latches, slow, trials):
    load = None
    if slow:
        load = subprocess.Popen([sys.executable, LOAD_GEN, "slowloris", "--port", str(port),
                                 "--connections", str(slow), "--source", "127.0.0.1", "--drip-s",
                                 "1", "--byte", "--seconds", "60"], stdout=subprocess.PIPE, text=True)
        time.sleep(3.0)  # all opened and dripping
    answered, latched, failed = [], [], collections.Counter()
    try:
        for _ in range(trials):
            if load is not None and load.poll() is not None:
                break
            unlatch(base, session)
            latches.arm()
            status, answer_s, sent_unix, reply = estop(port)
            if status != 200:
                code = re.search(rb'"message":"([a-z_]+)"', reply)
                failed[f"{status} {code.group(1).decode() if code else ''}".strip()] += 1
                continue
            at = latches.wait(2.0)
            if at is None:
                failed["no latched sample within 2 s"] += 1
                continue
            answered.append(answer_s)
            latched.append(at - sent_unix)
    finally:
        if load is not None:
            load.kill()
            load.wait()
    return answered, latched, failed


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--slow", default="0,150,1000")
    p.add_argument("--build", default=os.path.join(ROOT, "build"))
    args = p.parse_args()
    if os.environ.get("ANKLE_IN_NETNS") != "1":
        os.environ["ANKLE_IN_NETNS"] = "1"
        os.execv(os.path.join(ROOT, "scripts", "netns.sh"),
                 [os.path.join(ROOT, "scripts", "netns.sh"), sys.executable, *sys.argv])
    ankled = os.path.join(args.build, "bin", "ankled")
    data = tempfile.mkdtemp(prefix="ankled-bench-")
    port = 18282
    subprocess.run([ankled, "user", "add", "bench", "--role", "therapist", "--password-stdin",
                    "--data-dir", data], input=PASSWORD + "\n", text=True, check=True,
                   capture_output=True)
    with open(os.path.join(data, "ankled.log"), "w") as log:
        proc = subprocess.Popen([ankled, "--data-dir", data, "--listen", f"127.0.0.1:{port}"],
                                stdout=subprocess.DEVNULL, stderr=log)
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        for _ in range(200):
            try:
                if requests.get(base + "/health", timeout=1).status_code == 200:
                    break
            except requests.ConnectionError:
                time.sleep(0.05)
        token = requests.post(base + "/auth/login", json={"username": "bench", "password": PASSWORD},
                              timeout=10).json()["token"]
        session = requests.Session()
        session.mount("http://", FromObserverSource())
        session.headers["Authorization"] = f"Bearer {token}"
        latches = Latches(port, token)
        print("| slow sockets | e-stops | answered p50 / p99 / max | latched p50 / p99 / max | not 200 |")
        print("|---|---|---|---|---|")
        for slow in (int(n) for n in args.slow.split(",")):
            answered, latched, failed = scenario(port, base, session, latches, slow, args.trials)
            lost = ", ".join(f"{n} × {why}" for why, n in failed.items()) or "0"
            print(f"| {slow} | {len(answered)} | {percentiles(answered)} | {percentiles(latched)} | "
                  f"{lost} |", flush=True)
        latches.close()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        shutil.rmtree(data, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
