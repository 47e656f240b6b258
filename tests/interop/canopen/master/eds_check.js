#!/usr/bin/env node
// A node-canopen master checks each node on a udp: bus against its own shipped EDS, read with
// node-canopen's EDS parser (canopen's Eds): after an NMT reset node, every entry of the file
//   exists           an upload does not abort 0x06020000 / 0x06090011,
//   has its type     the upload's length is its DataType's (strings and domains: any),
//   has its access   a write to a ro/const entry aborts 0x06010002, a read of a wo one 0x06010001,
//   has its default  the upload is its DefaultValue ($NODEID on this node), except for what the
//                    device measures (ro and PDO-mappable: statusword, actual values, inputs).
// One named check per entry (`1.eds.0x1018sub4`), `node N: M entries` for each node, and
// `N passed, N failed` at the end.
//   node eds_check.js --bus udp:127.0.0.1:PORT --node 1=path/to.eds [--node 10=other.eds]...
'use strict';

const { Eds, DataType } = require('canopen');
const { Harness, expect, fail, hex } = require('./harness');

const SIZE = {
  [DataType.BOOLEAN]: 1, [DataType.INTEGER8]: 1, [DataType.UNSIGNED8]: 1,
  [DataType.INTEGER16]: 2, [DataType.UNSIGNED16]: 2,
  [DataType.INTEGER32]: 4, [DataType.UNSIGNED32]: 4, [DataType.REAL32]: 4,
  [DataType.INTEGER64]: 8, [DataType.UNSIGNED64]: 8, [DataType.REAL64]: 8,
};
const ABORT = { no_object: 0x06020000, no_subindex: 0x06090011, read_only: 0x06010002, write_only: 0x06010001 };
const BOOT_UP_MS = 1000;

function args(argv) {
  const out = { bus: null, nodes: [] };
  for (let i = 2; i < argv.length; i += 2) {
    const [k, v] = [argv[i], argv[i + 1]];
    if (k === '--bus') out.bus = v;
    else if (k === '--node') {
      const [id, path] = v.split('=');
      out.nodes.push({ id: Number(id), path });
    } else throw new Error(`unknown argument ${k}`);
  }
  if (!out.bus || out.nodes.length === 0) throw new Error('usage: eds_check.js --bus URI --node ID=EDS...');
  return out;
}

/** Every VAR of the file: objects and sub-indices, by index and sub-index. */
function entriesOf(eds) {
  const out = [];
  for (const object of eds.values()) {
    if (object.index < 0x1000) continue; // the data type definitions node-canopen adds itself
    if (object.subNumber === undefined) {
      out.push({ index: object.index, subIndex: 0, entry: object, key: hex(object.index) });
      continue;
    }
    for (let sub = 0; sub < 256; ++sub) {
      const entry = object.at(sub);
      if (entry) out.push({ index: object.index, subIndex: sub, entry, key: `${hex(object.index)}sub${sub.toString(16).toUpperCase()}` });
    }
  }
  return out.sort((a, b) => a.index - b.index || a.subIndex - b.subIndex);
}

/** The bytes a DefaultValue stands for on `node` (CiA 306: decimal, 0x hex, 0-led octal, + $NODEID). */
function defaultBytes(entry, node) {
  const text = entry.defaultValue === undefined ? '' : String(entry.defaultValue).trim();
  const size = SIZE[entry.dataType];
  if (size === undefined) {
    if (entry.dataType === DataType.VISIBLE_STRING) return Buffer.from(text, 'latin1');
    return Buffer.from(text, 'hex');
  }
  if (entry.dataType === DataType.REAL32 || entry.dataType === DataType.REAL64) {
    const b = Buffer.alloc(size);
    if (size === 4) b.writeFloatLE(Number(text || 0)); else b.writeDoubleLE(Number(text || 0));
    return b;
  }
  let value = 0n;
  for (const term of (text || '0').split('+')) {
    const t = term.trim();
    if (t.toUpperCase() === '$NODEID') value += BigInt(node);
    else if (/^-?0[0-7]+$/.test(t)) value += BigInt(t.startsWith('-') ? -parseInt(t.slice(1), 8) : parseInt(t, 8));
    else value += BigInt(t); // decimal or 0x
  }
  const b = Buffer.alloc(size);
  const bits = BigInt(size * 8);
  const unsigned = value < 0n ? value + (1n << bits) : value;
  for (let i = 0; i < size; ++i) b[i] = Number((unsigned >> BigInt(8 * i)) & 0xffn);
  return b;
}

// node-canopen keeps PDOMapping as the file's text ('0'/'1') when it read it from a file.
const mappable = (entry) => entry.pdoMapping === true || entry.pdoMapping === '1' || entry.pdoMapping === 1;
/** What the device measures (ro and mappable into a TPDO): its value is the world's, not a default. */
const measured = (entry) => String(entry.accessType).toLowerCase() === 'ro' && mappable(entry);

async function resetNode(h, node) {
  const mark = h.mark();
  h.nmt('reset_node', node);
  expect(await h.waitHeartbeat(node, 0, BOOT_UP_MS, mark), `no boot-up within ${BOOT_UP_MS} ms of NMT reset node`);
}

async function checkNode(h, node, path) {
  const eds = Eds.fromFile(path);
  const entries = entriesOf(eds);
  console.log(`# node ${node}: ${path}`);
  console.log(`node ${node}: ${entries.length} entries`);
  await h.check(`${node}.eds.reset_node`, () => resetNode(h, node));
  for (const { index, subIndex, entry, key } of entries) {
    await h.check(`${node}.eds.${key}`, async () => {
      const access = String(entry.accessType).toLowerCase();
      const size = SIZE[entry.dataType];
      if (access === 'wo') {
        const code = await h.abortOf(h.read(node, index, subIndex));
        expect(code === ABORT.write_only, `read of a wo entry: ${code === null ? 'no abort' : hex(code, 8)}; expected ${hex(ABORT.write_only, 8)}`);
        return;
      }
      let value;
      try {
        value = await h.read(node, index, subIndex);
      } catch (e) {
        if (e.code === undefined) throw e;
        fail(`upload aborted ${hex(e.code >>> 0, 8)} (${entry.parameterName})`);
      }
      if (size !== undefined)
        expect(value.length === size, `${value.length} bytes uploaded; DataType ${hex(entry.dataType)} has ${size}`);
      if (!measured(entry)) {
        const want = defaultBytes(entry, node);
        expect(value.equals(want), `reads ${value.toString('hex')} after reset; DefaultValue ${entry.defaultValue} is ${want.toString('hex')}`);
      }
      if (access === 'ro' || access === 'const') {
        const code = await h.abortOf(h.write(node, index, subIndex, value));
        expect(code === ABORT.read_only, `write of a ${access} entry: ${code === null ? 'taken' : hex(code, 8)}; expected ${hex(ABORT.read_only, 8)}`);
      }
    });
  }
  // Nothing the checks did may stay: leave the node freshly reset.
  await resetNode(h, node).catch(() => {});
}

async function main() {
  const a = args(process.argv);
  const h = await Harness.open(a.bus);
  await new Promise((r) => setTimeout(r, 200));
  try {
    for (const { id, path } of a.nodes) await checkNode(h, id, path);
  } finally {
    await h.close();
  }
  const { passed, failed } = h.summary();
  console.log(`${passed} passed, ${failed} failed`);
  process.exitCode = failed === 0 && passed > 0 ? 0 : 1;
}

main().catch((e) => {
  console.error(`eds_check: ${e.stack || e}`);
  process.exitCode = 2;
});
