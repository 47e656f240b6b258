"""A login flood for test_security_probe.py, run as its own process (an attacker's machine, and
so that the measuring test process is not slowed by it): `threads` threads, each from its own
loopback address (127.0.0.<first>, <first>+1, ...), post /auth/login with a new user name each
time, on keep-alive connections, for `seconds` (at most 60). Every answer is checked against
docs/openapi.json (contract.py). Prints one JSON line: the answers by status and the contract
violations.

  login_flood.py --port P [--threads 24] [--seconds 8] [--first 10]
"""
import argparse
import json
import sys
import threading
import time

import requests

import contract


class SourceAddress(requests.adapters.HTTPAdapter):
    def __init__(self, address):
        self.address = address
        super().__init__()

    def init_poolmanager(self, *args, **kwargs):
        kwargs["source_address"] = (self.address, 0)
        super().init_poolmanager(*args, **kwargs)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--threads", type=int, default=24)
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--first", type=int, default=10)
    args = p.parse_args()
    seconds = min(args.seconds, 60.0)  # bounded whatever the caller asks
    threads = min(args.threads, 200)
    contract.install()
    url = f"http://127.0.0.1:{args.port}/api/v1/auth/login"
    deadline = time.monotonic() + seconds
    lock = threading.Lock()
    answers = {}

    def flood(i):
        http = requests.Session()
        http.mount("http://", SourceAddress(f"127.0.0.{args.first + i}"))
        n = 0
        while time.monotonic() < deadline:
            n += 1
            try:
                code = str(http.post(url, json={"username": f"flood{i}x{n}", "password": "not-the-password"},
                                     timeout=20).status_code)
            except contract.ContractError:
                code = "contract_violation"
            except requests.RequestException:
                code = "connection_error"
            with lock:
                answers[code] = answers.get(code, 0) + 1

    workers = [threading.Thread(target=flood, args=(i,)) for i in range(threads)]
    for t in workers:
        t.start()
    for t in workers:
        t.join()
    print(json.dumps({"answers": answers, "violations": contract.violations[:20]}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
