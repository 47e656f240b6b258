"""N WebSocket clients subscribed to telemetry at R Hz for S seconds; prints the latency from
the sample (its time on the wall clock, `sample_unix_s`) to its arrival at each client.
   ws_latency.py HOST:PORT TOKEN CLIENTS RATE_HZ SECONDS"""
import json
import sys
import threading
import time
import urllib.request

import websocket

host, token, clients, rate, seconds = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])


def ticket():
    req = urllib.request.Request(f"http://{host}/api/v1/auth/ws-ticket", method="POST",
                                 headers={"Authorization": "Bearer " + token})
    return json.load(urllib.request.urlopen(req))["ticket"]


latencies, counts = [], []
lock = threading.Lock()


def client():
    ws = websocket.create_connection(f"ws://{host}/api/v1/ws?ticket={ticket()}", timeout=5)
    ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "subscribe",
                        "params": {"topics": ["telemetry"], "rate_hz": rate}}))
    mine, n = [], 0
    end = time.time() + seconds
    while time.time() < end:
        m = json.loads(ws.recv())
        if m.get("method") == "telemetry":
            mine.append(time.time() - m["params"]["sample_unix_s"])
            n += 1
    ws.close()
    with lock:
        latencies.extend(mine)
        counts.append(n)


threads = [threading.Thread(target=client) for _ in range(clients)]
for t in threads:
    t.start()
for t in threads:
    t.join()
latencies.sort()
pct = lambda p: latencies[min(len(latencies) - 1, int(p * len(latencies)))] * 1e3
print(f"websocket: {clients} clients x {rate:g} Hz for {seconds:g} s: {len(latencies)} samples "
      f"({min(counts)}..{max(counts)} per client), latency p50 {pct(0.5):.2f} ms, "
      f"p99 {pct(0.99):.2f} ms, max {latencies[-1] * 1e3:.2f} ms")
