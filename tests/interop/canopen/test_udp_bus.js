// The adapter moves every frame byte for byte, both ways, between node-canopen and this project's
// own `udp:` transport (ankle-udp-bus-peer, drivers/can/src/udp_bus.cpp): every standard id
// 0..0x7FF, every DLC 0..8, random data (seeded, the seed printed). Frames node-canopen cannot
// take (extended, remote) are counted and not passed on. Run by ctest (interop.canopen_adapter)
// with `node --test` in a loopback-only network namespace.
'use strict';

const assert = require('node:assert/strict');
const { spawn } = require('node:child_process');
const readline = require('node:readline');
const test = require('node:test');

const { Device } = require('canopen');
const { UdpBus } = require('./udp_bus');
const { freeUdpBus, makeRandom, sleep } = require('./support');

const PEER = process.env.UDP_PEER || `${__dirname}/../../../build/bin/ankle-udp-bus-peer`;
const SEED = Number(process.env.SEED || Date.now() % 1000000);

/** Every standard id once, DLC cycling 0..8, random bytes. */
function frames() {
  const random = makeRandom(SEED);
  const out = [];
  for (let id = 0; id <= 0x7ff; ++id) {
    const data = Buffer.alloc((id * 7) % 9);
    for (let i = 0; i < data.length; ++i) data[i] = Math.floor(random() * 256);
    out.push({ id, data });
  }
  return out;
}

const CANDUMP = /^\(\d+\.\d+\) \S+ ([0-9A-F]{3})#([0-9A-F]*)$/;

function hex(f) {
  return `${f.id.toString(16).toUpperCase().padStart(3, '0')}#${f.data.toString('hex').toUpperCase()}`;
}

function startPeer(args) {
  const child = spawn(PEER, args, { stdio: ['pipe', 'pipe', 'inherit'] });
  const lines = readline.createInterface({ input: child.stdout });
  const exited = new Promise((resolve) => child.on('exit', (code) => resolve(code)));
  return { child, lines, exited };
}

test(`node-canopen → udp bus: 2048 frames byte for byte (seed ${SEED})`, { timeout: 60000 }, async () => {
  const uri = `udp:127.0.0.1:${await freeUdpBus()}`;
  const sent = frames();
  const peer = startPeer(['--bus', uri, '--receive', String(sent.length), '--timeout-s', '30']);
  const got = [];
  const ready = new Promise((resolve) =>
    peer.lines.on('line', (line) => {
      if (line === 'ready') resolve();
      const m = CANDUMP.exec(line);
      if (m) got.push({ id: parseInt(m[1], 16), data: Buffer.from(m[2], 'hex') });
    }),
  );
  await ready;
  const bus = await UdpBus.open(uri);
  const device = bus.attach(new Device({ id: 0x7e }));
  await sleep(100); // the hellos have been exchanged
  // Through node-canopen's own send path: a protocol module's send() → the Device's 'message'.
  for (let i = 0; i < sent.length; ++i) {
    device.nmt.send(sent[i].id, sent[i].data);
    if (i % 32 === 31) await sleep(2);
  }
  assert.equal(await peer.exited, 0, 'the peer did not receive every frame');
  await bus.close();
  assert.equal(got.length, sent.length);
  for (let i = 0; i < sent.length; ++i) assert.equal(hex(got[i]), hex(sent[i]), `frame ${i}`);
});

test(`udp bus → node-canopen: 2048 frames byte for byte, the rest not passed (seed ${SEED})`, { timeout: 60000 }, async () => {
  const uri = `udp:127.0.0.1:${await freeUdpBus()}`;
  const sent = frames();
  const bus = await UdpBus.open(uri);
  const device = new Device({ id: 0x7e });
  const got = [];
  const receive = device.receive.bind(device);
  device.receive = (m) => {
    got.push({ id: m.id, data: Buffer.from(m.data) });
    receive(m); // node-canopen takes it as it would any frame (the device is not started)
  };
  bus.attach(device);
  const peer = startPeer(['--bus', uri, '--send']);
  // Frames node-canopen cannot represent: an extended one and two remote requests.
  const others = ['1ABCDEF0#1122', '123#R', '7FF#R'];
  for (const f of [...sent.map(hex), ...others]) peer.child.stdin.write(f + '\n');
  peer.child.stdin.end();
  assert.equal(await peer.exited, 0);
  const deadline = Date.now() + 10000;
  while (got.length < sent.length && Date.now() < deadline) await sleep(20);
  await sleep(50);
  await bus.close();
  assert.equal(got.length, sent.length, 'frames lost or extra frames passed on');
  for (let i = 0; i < sent.length; ++i) assert.equal(hex(got[i]), hex(sent[i]), `frame ${i}`);
  assert.equal(bus.ignored, others.length, 'extended and remote frames are not passed on');
});

test('wire layout of struct can_frame: id little-endian, DLC in byte 4, data from byte 8', () => {
  const { encodeFrame, decodeFrame } = require('./udp_bus');
  const wire = encodeFrame({ id: 0x5a1, data: Buffer.from([1, 2, 3]) });
  assert.deepEqual([...wire], [0xa1, 0x05, 0, 0, 3, 0, 0, 0, 1, 2, 3, 0, 0, 0, 0, 0]);
  assert.deepEqual(decodeFrame(wire), { id: 0x5a1, data: Buffer.from([1, 2, 3]) });
  assert.equal(decodeFrame(Buffer.alloc(15)), null, 'not 16 bytes');
  const long = Buffer.from(wire);
  long[4] = 9;
  assert.equal(decodeFrame(long), null, 'DLC over 8');
  assert.throws(() => encodeFrame({ id: 0x800, data: Buffer.alloc(0) }), RangeError);
  assert.throws(() => encodeFrame({ id: 1, data: Buffer.alloc(9) }), RangeError);
});
