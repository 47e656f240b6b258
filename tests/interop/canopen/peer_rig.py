"""A robot whose nodes are, wholly or partly, node-canopen peers written from the profiles alone
(drive/device.js: CiA 402 drives loaded from their EDS, a CiA 404-like force node), described by
a bus description ([[bus.node]] tables, docs/can.md): ankle-sim simulates what the description
has and the peers are not (`--config` with the same tables, `--omit-node` for each peer), ankled
boots and runs the whole over REST on one udp: bus. The descriptions are written here from
dicts (peers-device.toml read with tomllib, changed, written back) so that a test can change one
key and nothing else."""
import os
import tempfile
import time
import tomllib

from peers import HERE, loaded_bus_settings, NODE, ROOT, Proc, free_udp_bus, read_trace, start_sim

import sys
sys.path.insert(0, os.path.join(ROOT, "tests/api"))
from conftest import Server  # noqa: E402  (tests/api/conftest.py)

PEERS_DEVICE = os.path.join(HERE, "peers-device.toml")
SIM_DRIVE_IDENTITY = {"vendor_id": 0x00A4C1E0, "product_code": 0x192, "revision_min": 0x00010000, "revision_max": 0x0001FFFF}
HEX_KEYS = {"vendor_id", "product_code", "revision_min", "revision_max", "index", "device_profile"}


def peers_nodes():
    """The [[bus.node]] tables of peers-device.toml, as dicts."""
    with open(PEERS_DEVICE, "rb") as f:
        return tomllib.load(f)["bus"]["node"]


def mixed_nodes():
    """Legs 1 and 3 ankle-sim's drives (nodes 1 and 3, the default's: their load cell 0x2100 in
    their own TPDO2), leg 2 the node-canopen drive 32 with its force from the node-canopen force
    node 40 (channel 2), the strap I/O ankle-sim's node 10."""
    nodes = peers_nodes()
    by_role = {n["role"]: n for n in nodes}
    out = []
    for leg in (1, 3):
        out.append({"role": f"leg{leg}", "node_id": leg, "eds": "ankle-sim-drive.eds", "encoder": "absolute",
                    "identity": dict(SIM_DRIVE_IDENTITY)})
    leg2 = dict(by_role["leg2"])
    leg2["force"] = dict(leg2["force"], subindex=2)
    out.insert(1, leg2)
    io = dict(by_role["strap_io"], node_id=10, dcf="peer-node-10.dcf")
    out += [io, by_role["force"]]
    return out


def _value(key, v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return f"0x{v:08X}" if key in HEX_KEYS and key != "index" else (f"0x{v:04X}" if key == "index" else str(v))
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(k, x)}" for k, x in v.items()) + " }"
    return '"' + v + '"'


def to_toml(nodes):
    return "".join("[[bus.node]]\n" + "".join(f"{k} = {_value(k, v)}\n" for k, v in n.items()) + "\n" for n in nodes)


def peer_args(nodes, incremental=False):
    """device.js arguments for the nodes of a description ankle-sim does not have: drives whose
    identity is a node-canopen one (vendor 0), and the force node."""
    args = []
    for n in nodes:
        if n["role"].startswith("leg") and n["identity"]["vendor_id"] == 0:
            kind = "incremental" if n.get("encoder") == "incremental" else "absolute"
            mount = "inverted" if n["units"]["inverted"] else "normal"
            # An absolute drive homed on its current position (35/37) reads 0x607C there: it powers
            # up at the neutral length, where the description's home offset (0) is true. An
            # incremental one powers up 1.5 mm off it, as the node-canopen drive of rig.py does.
            at = 0 if kind == "absolute" else 1500
            args += ["--drive", f"{n['node_id']}:eds=cia402-{kind}.eds,lead-um=5000,mount={mount},encoder={kind},at-um={at}"]
    force = next((n for n in nodes if n["role"] == "force"), None)
    if force:
        wired = [f"{x['force']['subindex']}={x['node_id']}" for x in nodes
                 if x["role"].startswith("leg") and x.get("force", {}).get("node_id") == force["node_id"]]
        args += ["--force", f"{force['node_id']}:eds=cia404-force.eds," + ",".join(wired)]
    return args


def sim_nodes(nodes):
    """The description ankle-sim is given: `nodes` without a force node the peers provide, and
    the peer legs' forces from their own drive as the default's (ankle-sim cannot leave its
    force node out: `--omit-node 40` is refused, drivers/sim/src/sim_device.cpp; the legs it
    omits are not simulated, so where their force comes from does not matter to it)."""
    peers = set(peer_node_ids(nodes))
    out = []
    for n in nodes:
        if n["role"] == "force" and n["node_id"] in peers:
            continue
        if n["node_id"] in peers and "force" in n:
            n = {k: v for k, v in n.items() if k != "force"}
        out.append(n)
    return out


def peer_node_ids(nodes):
    args = peer_args(nodes)
    return [int(v.split(":")[0]) for v in args[1::2]]


class PeerRig:
    """ankle-sim, the node-canopen peers (device.js) and ankled on one udp: bus, from `nodes`.
    `peers_nodes`: the nodes the peers process is started with (default: `nodes`), so that a test
    can describe a device other than the one on the bus."""

    def __init__(self, tmp, nodes, seed=1, peers_nodes=None):
        self.tmp = str(tmp)
        self.nodes = nodes
        self.uri = f"udp:127.0.0.1:{free_udp_bus()}"
        self.trace = os.path.join(self.tmp, "bus.log")
        self.data_dir = tempfile.mkdtemp(prefix="ankled-peers-", dir=self.tmp)
        self.config = os.path.join(self.data_dir, "ankled.toml")
        on_bus = peers_nodes or nodes
        with open(self.config, "w") as f:  # peers.loaded_bus_settings says why
            f.write(f'[device]\ncan = "{self.uri}"\n' + loaded_bus_settings()
                    + to_toml(nodes))
        sim_config = os.path.join(self.data_dir, "sim.toml")
        with open(sim_config, "w") as f:
            f.write(to_toml(sim_nodes(on_bus)))
        omit = [x for node in peer_node_ids(on_bus) if any(n["node_id"] == node and n["role"] != "force" for n in on_bus)
                for x in ("--omit-node", str(node))]
        self.sim = start_sim(self.uri, self.tmp, "--config", sim_config, *omit, can_log=self.trace)
        self.peers = None
        if peer_args(on_bus):  # none: the all-ankle-sim device
            rt = ["chrt", "-f", "60"] if os.geteuid() == 0 else []
            self.peers = Proc([*rt, NODE, os.path.join(HERE, "drive/device.js"), "--bus", self.uri, "--seed", str(seed),
                               *peer_args(on_bus)], os.path.join(self.tmp, "peers.out"))
            assert self.peers.wait_output("ready", 15), self.peers.output()
        self.server = None

    def daemon(self, health=200):
        self.server = Server(data_dir=self.data_dir, extra=["--config", self.config])
        self.server.add_users()
        self.server.start(health=health)
        return self.server.login("therapist")

    def set_strap(self, closed):
        """The strap opened (the foot taken out) or closed (strapped in) on ankle-sim's strap I/O
        node, as hands do on the product's; the master sees it in the node's next TPDO1."""
        ack = "stdin: strap-" + ("close" if closed else "open")
        before = self.sim.output().count(ack)
        self.sim.tell("strap-close" if closed else "strap-open")
        deadline = time.time() + 5
        while self.sim.output().count(ack) == before:
            assert time.time() < deadline, self.sim.output()
            time.sleep(0.02)

    def log(self):
        with open(os.path.join(self.data_dir, "ankled.log")) as f:
            return f.read()

    def frames(self):
        return read_trace(self.trace)

    def stop(self):
        if self.server:
            self.server.stop()
        if self.peers:
            self.peers.stop()
        self.sim.stop()
