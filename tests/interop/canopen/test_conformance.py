"""A node-canopen master (master/conformance.js) checks every node ankle-sim simulates, drives 1-3
(CiA 402) and the I/O node 10 (CiA 401), against CiA 301/402 and ../shared/canopen-expectations.md:
one line per named check, and the test passes only when every check does. Run by ctest
(interop.canopen_conformance) in a loopback-only network namespace."""
import os
import re
import subprocess

from peers import HERE, NODE, free_udp_bus, start_sim

SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed$", re.M)


def test_every_simulated_node_meets_cia_301_402(tmp_path):
    uri = f"udp:127.0.0.1:{free_udp_bus()}"
    sim = start_sim(uri, str(tmp_path))
    try:
        r = subprocess.run([NODE, os.path.join(HERE, "master/conformance.js"), "--bus", uri],
                           capture_output=True, text=True, timeout=480)
    finally:
        sim.stop()
    print(r.stdout)
    summary = SUMMARY.findall(r.stdout)
    assert summary, f"no closing line; exit {r.returncode}\n{r.stderr}"
    passed, failed = map(int, summary[-1])
    # At least the 104 expectations of the list, for each of the four nodes most of them.
    assert passed + failed >= 104 * 3, f"only {passed + failed} checks ran"
    failures = [line for line in r.stdout.splitlines() if line.startswith("FAIL ")]
    assert failed == 0 and r.returncode == 0, f"{failed} of {passed + failed} checks failed:\n" + "\n".join(failures)
