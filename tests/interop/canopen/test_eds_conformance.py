"""A node-canopen master (master/eds_check.js) checks each node ankle-sim simulates against its own
shipped EDS (drivers/sim/eds/), read by node-canopen's EDS parser: every entry exists, has its
type (upload length), its access (ro written, wo read: aborts) and its default after an NMT
reset. Passes only when every entry of every file was checked and every check passed. Run by
ctest (interop.canopen_eds) in a loopback-only network namespace."""
import os
import re
import subprocess

from peers import HERE, NODE, ROOT, free_udp_bus, start_sim

EDS_DIR = os.path.join(ROOT, "drivers/sim/eds")
NODES = {1: "ankle-sim-drive.eds", 2: "ankle-sim-drive.eds", 3: "ankle-sim-drive.eds",
         10: "ankle-sim-io.eds"}
SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed$", re.M)
ENTRIES = re.compile(r"^node (\d+): (\d+) entries$", re.M)


def entries_in(path):
    """The file's VAR entries counted here, independently of node-canopen: the sub-index
    sections and the object sections without SubNumber."""
    sections, current = {}, None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith("["):
                current = line[1:-1].upper()
                sections[current] = set()
            elif "=" in line and current:
                sections[current].add(line.split("=", 1)[0].strip().lower())
    subs = [s for s in sections if re.fullmatch(r"[0-9A-F]{4}SUB[0-9A-F]+", s)]
    variables = [s for s, keys in sections.items()
                 if re.fullmatch(r"[0-9A-F]{4}", s) and "subnumber" not in keys]
    return len(subs) + len(variables)


def test_every_simulated_node_matches_its_shipped_eds(tmp_path):
    uri = f"udp:127.0.0.1:{free_udp_bus()}"
    sim = start_sim(uri, str(tmp_path))
    argv = [NODE, os.path.join(HERE, "master/eds_check.js"), "--bus", uri]
    for node, name in NODES.items():
        argv += ["--node", f"{node}={os.path.join(EDS_DIR, name)}"]
    try:
        r = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    finally:
        sim.stop()
    print(r.stdout)
    summary = SUMMARY.findall(r.stdout)
    assert summary, f"no closing line; exit {r.returncode}\n{r.stderr}"
    passed, failed = map(int, summary[-1])
    checked = {int(n): int(count) for n, count in ENTRIES.findall(r.stdout)}
    for node, name in NODES.items():
        expected = entries_in(os.path.join(EDS_DIR, name))
        assert checked.get(node) == expected, \
            f"node {node}: node-canopen read {checked.get(node)} entries of {name}, the file has {expected}"
    # One check per entry and the reset of each node.
    assert passed + failed == sum(checked.values()) + len(NODES), f"{passed + failed} checks ran"
    failures = [line for line in r.stdout.splitlines() if line.startswith("FAIL ")]
    assert failed == 0 and r.returncode == 0, \
        f"{failed} of {passed + failed} checks failed:\n" + "\n".join(failures)
