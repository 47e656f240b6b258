// The frame-only adapter between node-canopen (npm `canopen`) and this project's `udp:` bus
// (drivers/can/src/udp_bus.cpp, docs/can.md): SocketCAN `struct can_frame` bytes (16, can_id
// little-endian) in UDP datagrams on loopback. The bus occupies PORT .. PORT+7; a node binds the
// first free port, announces itself with a 1-byte hello (on open and every second), answers a
// newcomer's hello, and sends every frame to the nodes heard from in the last 3 s (to every slot
// while it has heard no one). It moves frames and nothing else: no CANopen here, so what the
// node-canopen peers say on the bus is node-canopen's own.
'use strict';

const dgram = require('node:dgram');
const { EventEmitter } = require('node:events');

const SLOTS = 8;
const WIRE_SIZE = 16;
const HELLO = Buffer.from('H');
const HELLO_PERIOD_MS = 1000;
const ALIVE_MS = 3000;
// can_id flag bits of linux/can.h.
const EFF_FLAG = 0x80000000;
const RTR_FLAG = 0x40000000;
const ERR_FLAG = 0x20000000;
const STANDARD_ID_MASK = 0x7ff;

/** The 16 wire bytes of a standard data frame {id, data}. */
function encodeFrame({ id, data }) {
  if (!Number.isInteger(id) || id < 0 || id > STANDARD_ID_MASK)
    throw new RangeError(`CAN id ${id} is not a standard (11-bit) id`);
  if (data.length > 8) throw new RangeError(`CAN frame of ${data.length} bytes`);
  const wire = Buffer.alloc(WIRE_SIZE);
  wire.writeUInt32LE(id, 0);
  wire[4] = data.length;
  Buffer.from(data).copy(wire, 8);
  return wire;
}

/**
 * The frame in 16 wire bytes: {id, data} for a standard data frame; {error|extended|remote:
 * true, id} for the others (node-canopen speaks none of them); null when it is no can_frame.
 */
function decodeFrame(wire) {
  if (wire.length !== WIRE_SIZE) return null;
  const raw = wire.readUInt32LE(0);
  const dlc = wire[4];
  if (dlc > 8) return null;
  if (raw & ERR_FLAG) return { error: true, id: raw & 0x1fffffff };
  if (raw & EFF_FLAG) return { extended: true, id: raw & 0x1fffffff };
  if ((raw & 0x1fffffff) > STANDARD_ID_MASK) return null;
  if (raw & RTR_FLAG) return { remote: true, id: raw & STANDARD_ID_MASK };
  return { id: raw & STANDARD_ID_MASK, data: Buffer.from(wire.subarray(8, 8 + dlc)) };
}

/** `udp:127.0.0.1:PORT` → {host, port}; loopback only, as udp_bus.cpp has it. */
function parseUri(uri) {
  const m = /^udp:(\d+\.\d+\.\d+\.\d+):(\d+)$/.exec(uri);
  if (!m) throw new Error(`'${uri}': expected udp:HOST:PORT`);
  const port = Number(m[2]);
  if (!m[1].startsWith('127.')) throw new Error(`'${uri}': the UDP bus stays on loopback`);
  if (port < 1 || port > 65535 - SLOTS) throw new Error(`'${uri}': port out of range`);
  return { host: m[1], port };
}

/**
 * One node's place on the bus. Emits 'frame' ({id, data}) for every standard data frame another
 * node sent; counts the rest in `ignored`.
 */
class UdpBus extends EventEmitter {
  constructor(socket, host, basePort, slot) {
    super();
    this.socket = socket;
    this.host = host;
    this.basePort = basePort;
    this.slot = slot;
    this.lastHeard = new Array(SLOTS).fill(0);
    this.lastHello = 0;
    this.ignored = 0;
    this.sent = 0;
    this.received = 0;
    socket.on('message', (msg, rinfo) => this._receive(msg, rinfo));
    socket.on('error', (e) => this.emit('error', e));
    this._helloAll();
    // A node that only listens must stay known to the others, so hellos also go out on a timer.
    this.helloTimer = setInterval(() => this._helloAll(), HELLO_PERIOD_MS);
    this.helloTimer.unref();
  }

  /** Binds the first free slot of the bus named by `uri`. */
  static open(uri) {
    const { host, port } = parseUri(uri);
    const tryBind = (slot) =>
      new Promise((resolve, reject) => {
        if (slot >= SLOTS) {
          reject(new Error(`'${uri}': all ${SLOTS} node slots of the bus are in use`));
          return;
        }
        const socket = dgram.createSocket({ type: 'udp4', reuseAddr: false, recvBufferSize: 1 << 20 });
        socket.once('error', (e) => {
          socket.close();
          if (e.code === 'EADDRINUSE') resolve(tryBind(slot + 1));
          else reject(e);
        });
        socket.bind({ address: host, port: port + slot, exclusive: true }, () => {
          socket.removeAllListeners('error');
          resolve(new UdpBus(socket, host, port, slot));
        });
      });
    return tryBind(0);
  }

  /** Sends one standard data frame to every node heard from. */
  send(frame) {
    const now = Date.now();
    if (now - this.lastHello >= HELLO_PERIOD_MS) this._helloAll();
    const wire = encodeFrame(frame);
    let anyone = false;
    for (let i = 0; i < SLOTS; ++i) anyone = anyone || (i !== this.slot && this._alive(i, now));
    for (let i = 0; i < SLOTS; ++i) {
      if (i === this.slot || (anyone && !this._alive(i, now))) continue;
      this._sendTo(i, wire);
    }
    ++this.sent;
  }

  /** Connects a node-canopen Device (or anything with receive() and 'message' events). */
  attach(device) {
    device.on('message', (m) => this.send(m));
    this.on('frame', (f) => device.receive(f));
    return device;
  }

  close() {
    clearInterval(this.helloTimer);
    return new Promise((resolve) => this.socket.close(resolve));
  }

  _alive(i, now) {
    return this.lastHeard[i] > 0 && now - this.lastHeard[i] <= ALIVE_MS;
  }

  // An empty slot answers with ICMP port-unreachable, which an unconnected socket ignores.
  _sendTo(i, bytes) {
    this.socket.send(bytes, this.basePort + i, this.host, (e) => {
      if (e && e.code !== 'ECONNREFUSED' && e.code !== 'EAGAIN') this.emit('error', e);
    });
  }

  _helloAll() {
    this.lastHello = Date.now();
    for (let i = 0; i < SLOTS; ++i) if (i !== this.slot) this._sendTo(i, HELLO);
  }

  _receive(msg, rinfo) {
    const sender = rinfo.port - this.basePort;
    if (sender >= 0 && sender < SLOTS && sender !== this.slot) {
      const now = Date.now();
      const wasAlive = this._alive(sender, now);
      this.lastHeard[sender] = now;
      if (msg.length === 1) {
        // A hello: answer a newcomer so that it learns about this node at once.
        if (!wasAlive) this._sendTo(sender, HELLO);
        return;
      }
    }
    const frame = decodeFrame(msg);
    if (!frame || frame.data === undefined) {
      ++this.ignored;
      return;
    }
    ++this.received;
    this.emit('frame', frame);
  }
}

module.exports = { UdpBus, encodeFrame, decodeFrame, parseUri, SLOTS };
