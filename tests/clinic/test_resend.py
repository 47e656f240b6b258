"""The robot's resend schedule of its outbox records (server/dds/src/resend_schedule.hpp), end to
end: one robot of bench/records_load.cpp (ankled's DDS side, its outbox in memory) and a reader
of its OutboxRecords that never acknowledges (ankle-dds-logger): each record comes again 3 s,
then 6 s and 12 s after its last send, not every 3 s. Then a records service joins: the robot
sends what waits at once (a new match), the service acknowledges it, and nothing comes again
while the robot stays on."""
import json
import os
import subprocess
import threading
import time

from conftest import BIN_DIR, Records, wait_until
from robots import next_domain

LOAD = os.path.join(BIN_DIR, "ankle-records-load")
LOGGER = os.path.join(BIN_DIR, "ankle-dds-logger")
SCHEDULE_S = [0.0, 3.0, 9.0, 21.0]  # first send, then 3, 6 and 12 s after each last send
# A send's lateness: the publisher passes every 250 ms, on a machine other tests load.
LATE_S, EARLY_S = 1.5, 0.3


class ArrivalLog:
    """Each OutboxRecord's arrival times (monotonic), by sequence number."""

    def __init__(self, domain):
        self.proc = subprocess.Popen([LOGGER, "--domain", str(domain), "--topics",
                                      "ankle_rehab_OutboxRecord"], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = self.proc.stderr.readline()
        assert "listening on domain" in line, line
        self.arrivals = {}
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            now = time.monotonic()
            sample = json.loads(line).get("sample")
            if sample:
                with self.lock:
                    self.arrivals.setdefault(int(sample["seq"]), []).append(now)

    def snapshot(self):
        with self.lock:
            return {seq: list(times) for seq, times in self.arrivals.items()}

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=30)


def test_unacknowledged_records_come_again_at_growing_intervals_and_acknowledged_ones_stop(db):
    domain = next_domain()
    log = ArrivalLog(domain)
    load = records = None
    try:
        load = subprocess.Popen(
            [LOAD, "--robots", "1", "--dds-domain", str(domain), "--seconds", "1.5",
             "--per-minute", "60", "--repetitions", "1", "--drain", "60", "--linger", "10"],
            stdout=subprocess.PIPE, text=True)
        wait_until(lambda: log.snapshot(), "the robot's first OutboxRecord", timeout=30)
        first = min(t[0] for t in log.snapshot().values())
        time.sleep(max(0.0, first + 24.0 - time.monotonic()))
        unacknowledged = log.snapshot()
        assert len(unacknowledged) >= 4, unacknowledged
        for seq, times in unacknowledged.items():
            offsets = [t - times[0] for t in times]
            # Its first send may have gone before the logger matched: then its first arrival is
            # the resend 3 s later, and the next ones 6 and 12 s after that.
            expected = SCHEDULE_S if len(offsets) == 4 else [s - 3.0 for s in SCHEDULE_S[1:]]
            assert len(offsets) == len(expected), (seq, offsets)
            for got, want in zip(offsets, expected):
                assert want - EARLY_S <= got <= want + LATE_S, (seq, offsets)
        assert any(len(t) == 4 for t in unacknowledged.values()), unacknowledged

        records = Records(db, domain)
        wait_until(lambda: db.count("session_summaries") >= 1, "the service wrote the sessions")
        # Every record the robot sent is acknowledged once the load's outbox is empty: it then
        # lingers 10 s, resending anything still due; nothing may come.
        out = json.loads(load.communicate(timeout=120)[0])
        assert out["unacknowledged"] == 0, out
        after = log.snapshot()
        # Each record at most once more (what waited, sent at once when the service matched)...
        came_again = {seq: len(times) - len(unacknowledged.get(seq, []))
                      for seq, times in after.items()}
        assert all(n <= 1 for n in came_again.values()), came_again
        # ... and, acknowledged, never again in the 10 s the robot stayed on (an unacknowledged
        # one would have come again within 6 s).
        last_arrival = max(max(t) for t in after.values())
        assert time.monotonic() - last_arrival >= 9.0, "a record came again after its ack"
        assert out["robots"][0]["resent"]["resends"] >= 3 * len(unacknowledged), out
        stats = records.stop()
        assert stats["rejected"] == 0 and stats["conflicts"] == 0, records.stderr()
    finally:
        if load and load.poll() is None:
            load.kill()
        if records:
            records.stop()
        log.stop()
