// The node-canopen master of the conformance run: a node-canopen Device as node 0x7F on the
// udp: bus (through the frame-only adapter), with node-canopen's SDO client, NMT, SYNC producer,
// heartbeat producer and PDO producer, and a time-stamped log of every frame on the bus that
// the checks read. Checks are named, run in order, and print one line each:
//   PASS 2.cia402.pre_op_no_sync.shutdown
//   FAIL 2.value.0x6060_99_refused: written without an abort; expected 0x06090030
// and the run closes with `N passed, N failed`.
'use strict';

const { performance } = require('node:perf_hooks');
const { Device, DataType } = require('canopen');
const { UdpBus } = require('../udp_bus');
const { sleep } = require('../support');

const MASTER_ID = 0x7f;
const SDO_TIMEOUT_MS = 500;

/** A failed expectation (what was seen, and what the standard asks). */
class CheckFailure extends Error {}

function fail(why) {
  throw new CheckFailure(why);
}

function expect(condition, why) {
  if (!condition) fail(why);
}

const hex = (v, digits = 4) => '0x' + (v >>> 0).toString(16).toUpperCase().padStart(digits, '0');

const u8 = (v) => Buffer.from([v & 0xff]);
const u16 = (v) => { const b = Buffer.alloc(2); b.writeUInt16LE(v & 0xffff); return b; };
const i16 = (v) => { const b = Buffer.alloc(2); b.writeInt16LE(v); return b; };
const u32 = (v) => { const b = Buffer.alloc(4); b.writeUInt32LE(v >>> 0); return b; };
const i32 = (v) => { const b = Buffer.alloc(4); b.writeInt32LE(v | 0); return b; };
const i8 = (v) => { const b = Buffer.alloc(1); b.writeInt8(v); return b; };

class Harness {
  constructor(bus, device) {
    this.bus = bus;
    this.device = device;
    this.log = [];
    this.results = [];
    this.cycleHooks = new Map();
    this.syncTimer = null;
    this.serverNodes = new Set();
    this.rpdoObjects = new Map();
    bus.on('frame', (f) => this.log.push({ t: performance.now(), id: f.id, data: f.data }));
  }

  static async open(uri) {
    const bus = await UdpBus.open(uri);
    const device = new Device({ id: MASTER_ID });
    device.eds.setSyncCobId(0x80);
    device.eds.setSyncGenerationEnable(true);
    bus.attach(device);
    // What the master sends goes into the log too, so that the checks see the whole bus.
    const h = new Harness(bus, device);
    device.on('message', (m) => h.log.push({ t: performance.now(), id: m.id, data: m.data, own: true }));
    device.start();
    device.nmt.startNode(); // the master's own NMT state: operational (its heartbeat says so)
    return h;
  }

  async close() {
    this.stopSync();
    this.heartbeat(0);
    this.device.stop();
    await this.bus.close();
  }

  // ---- checks ----------------------------------------------------------------------------

  /** Runs one named check; a CheckFailure or any error fails it with its message. */
  async check(name, fn) {
    try {
      await fn();
      this.results.push({ name, ok: true });
      console.log(`PASS ${name}`);
    } catch (e) {
      const why = e instanceof CheckFailure ? e.message : `${e.name}: ${e.message}`;
      this.results.push({ name, ok: false, why });
      console.log(`FAIL ${name}: ${why}`);
    }
  }

  summary() {
    const passed = this.results.filter((r) => r.ok).length;
    return { passed, failed: this.results.length - passed };
  }

  // ---- the frame log -----------------------------------------------------------------------

  mark() {
    return this.log.length;
  }

  since(mark, predicate = () => true) {
    return this.log.slice(mark).filter(predicate);
  }

  /** The first frame from `mark` on that matches, waiting up to `ms`; null when none came. */
  async waitFrame(predicate, ms, mark = this.mark()) {
    const deadline = performance.now() + ms;
    let i = mark;
    for (;;) {
      for (; i < this.log.length; ++i) if (predicate(this.log[i])) return this.log[i];
      if (performance.now() > deadline) return null;
      await sleep(1);
    }
  }

  // ---- SDO (node-canopen's client) ----------------------------------------------------------

  _server(node) {
    if (!this.serverNodes.has(node)) {
      this.device.eds.addSdoClientParameter(node, 0x600 + node, 0x580 + node);
      this.serverNodes.add(node);
    }
  }

  /** Reads an object; resolves with its bytes, rejects with the SdoError (e.code the abort). */
  read(node, index, subIndex = 0, timeout = SDO_TIMEOUT_MS) {
    this._server(node);
    return this.device.sdo.upload({ deviceId: node, index, subIndex, timeout });
  }

  write(node, index, subIndex, data, timeout = SDO_TIMEOUT_MS) {
    this._server(node);
    return this.device.sdo.download({ deviceId: node, index, subIndex, data, timeout });
  }

  /** The abort code an SDO transfer ended with, or null when it succeeded. */
  async abortOf(transfer) {
    try {
      await transfer;
      return null;
    } catch (e) {
      if (e.code === undefined) throw e;
      return e.code >>> 0;
    }
  }

  /** True when the node has the object (an upload of it does not abort 0x06020000). */
  async has(node, index, subIndex = 0) {
    const code = await this.abortOf(this.read(node, index, subIndex));
    return code !== 0x06020000 && code !== 0x06090011 && code !== 0x05040000;
  }

  async readU8(node, index, sub = 0) { return (await this.read(node, index, sub)).readUInt8(0); }
  async readU16(node, index, sub = 0) { return (await this.read(node, index, sub)).readUInt16LE(0); }
  async readU32(node, index, sub = 0) { return (await this.read(node, index, sub)).readUInt32LE(0); }
  async readI8(node, index, sub = 0) { return (await this.read(node, index, sub)).readInt8(0); }

  /** Reads until `accept(value)` holds or `ms` pass; resolves with the last value read. */
  async pollUntil(readFn, accept, ms) {
    const deadline = performance.now() + ms;
    let value = await readFn();
    while (!accept(value) && performance.now() < deadline) {
      await sleep(5);
      value = await readFn();
    }
    return value;
  }

  // ---- NMT, heartbeat, SYNC, RPDOs --------------------------------------------------------

  nmt(command, node) {
    const nmt = this.device.nmt;
    const send = {
      start: () => nmt.startNode(node),
      stop: () => nmt.stopNode(node),
      pre_operational: () => nmt.enterPreOperational(node),
      reset_node: () => nmt.resetNode(node),
      reset_communication: () => nmt.resetCommunication(node),
    }[command];
    if (!send) throw new Error(`no NMT command ${command}`);
    send();
  }

  /** A heartbeat of `node` saying `state` from `mark` on, within `ms`. */
  waitHeartbeat(node, state, ms, mark = this.mark()) {
    return this.waitFrame((f) => f.id === 0x700 + node && f.data.length >= 1 && f.data[0] === state, ms, mark);
  }

  /** The master's own heartbeat producer (node-canopen's, 0x1017 of its dictionary); 0: off. */
  heartbeat(ms) {
    this.device.eds.setHeartbeatProducerTime(ms);
  }

  /** node-canopen's SYNC producer, driven here so that each cycle's RPDOs go out before it. */
  startSync(periodMs) {
    this.stopSync();
    this.syncTimer = setInterval(() => {
      for (const hook of this.cycleHooks.values()) hook();
      this.device.sync.write();
    }, periodMs);
  }

  stopSync() {
    clearInterval(this.syncTimer);
    this.syncTimer = null;
  }

  /**
   * A PDO of the master's (node-canopen's Pdo producer, written out before every SYNC while
   * `active`) carrying `objects` [{dataType, value}] to COB-ID `cobId`: the node's RPDO.
   * Returns setters for the values.
   */
  rpdo(cobId, types) {
    let entry = this.rpdoObjects.get(cobId);
    if (!entry) {
      const eds = this.device.eds;
      const objects = types.map((dataType, i) => {
        const index = 0x3000 + ((cobId & 0x7ff) << 3) + i;
        return eds.addEntry(index, { parameterName: `RPDO ${hex(cobId, 3)} object ${i}`, dataType, pdoMapping: true });
      });
      // Transmission type 0xFF: never sent by node-canopen itself, only by write() below.
      eds.addTransmitPdo({ cobId, transmissionType: 0xff, dataObjects: objects });
      entry = { objects };
      this.rpdoObjects.set(cobId, entry);
    }
    const set = (...values) => values.forEach((v, i) => { entry.objects[i].value = v; });
    const on = () => this.cycleHooks.set(cobId, () => this.device.pdo.write(cobId));
    const off = () => this.cycleHooks.delete(cobId);
    return { set, on, off };
  }

  /** One PDO written out now. */
  writePdo(cobId) {
    this.device.pdo.write(cobId);
  }
}

module.exports = { Harness, CheckFailure, fail, expect, hex, u8, u16, i16, u32, i32, i8, DataType, MASTER_ID };
