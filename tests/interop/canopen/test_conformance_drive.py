"""The conformance master (master/conformance.js) against the node-canopen drive (drive/drive.js)
alone on a udp: bus: a node written from CiA 301/402 passes every check, so the checks can pass
and the drive that tests/interop/canopen/test_drives.py puts in front of ankled conforms. Run by
ctest (interop.canopen_conformance_drive) in a loopback-only network namespace."""
import os
import re
import subprocess

from peers import HERE, NODE, free_udp_bus, start_drive

SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed$", re.M)


def test_the_node_canopen_drive_passes_every_check(tmp_path):
    uri = f"udp:127.0.0.1:{free_udp_bus()}"
    drive = start_drive(uri, str(tmp_path), 2)
    try:
        r = subprocess.run([NODE, os.path.join(HERE, "master/conformance.js"), "--bus", uri,
                            "--drives", "2", "--io", ""], capture_output=True, text=True, timeout=240)
    finally:
        drive.stop()
    print(r.stdout)
    summary = SUMMARY.findall(r.stdout)
    assert summary, f"no closing line; exit {r.returncode}\n{r.stderr}"
    passed, failed = map(int, summary[-1])
    assert passed >= 104, f"only {passed + failed} checks ran"
    failures = [line for line in r.stdout.splitlines() if line.startswith("FAIL ")]
    assert failed == 0 and r.returncode == 0, "\n".join(failures)
