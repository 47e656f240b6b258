#!/usr/bin/env node
// A node-canopen master that checks each node on a udp: bus against CiA 301/402/401 and
// ../../../shared/canopen-expectations.md, one named check per line, closing with
// `N passed, N failed` (exit status 0 only when none failed).
//   node conformance.js --bus udp:127.0.0.1:PORT [--drives 1,2,3] [--io 10] [--only PREFIX]
'use strict';

const { Harness } = require('./harness');
const c301 = require('./checks_301');
const { objectChecks, valueChecks } = require('./checks_402_objects');
const { powerChecks, cspChecks } = require('./checks_402_motion');
const { driveQuickStopChecks, driveFaultChecks, ioConsumerChecks } = require('./checks_reactions');

function args(argv) {
  const out = { bus: null, drives: [1, 2, 3], io: [10] };
  for (let i = 2; i < argv.length; ++i) {
    const [k, v] = [argv[i], argv[i + 1]];
    if (k === '--bus') out.bus = v;
    else if (k === '--drives') out.drives = v ? v.split(',').filter(Boolean).map(Number) : [];
    else if (k === '--io') out.io = v ? v.split(',').filter(Boolean).map(Number) : [];
    else throw new Error(`unknown argument ${k}`);
    ++i;
  }
  if (!out.bus) throw new Error('usage: conformance.js --bus udp:127.0.0.1:PORT [--drives 1,2,3] [--io 10]');
  return out;
}

async function checkNode(h, node, isDrive) {
  console.log(`# node ${node} (${isDrive ? 'CiA 402 drive' : 'CiA 401 I/O'})`);
  await c301.nmtChecks(h, node);
  await c301.sdoChecks(h, node, isDrive);
  await c301.pdoRecordChecks(h, node, isDrive);
  await c301.mappingChecks(h, node, isDrive);
  await objectChecks(h, node, isDrive);
  if (isDrive) {
    await valueChecks(h, node);
    await powerChecks(h, node);
    await cspChecks(h, node);
    await driveQuickStopChecks(h, node);
    await c301.resetNode(h, node).catch(() => {});
    await driveFaultChecks(h, node);
  } else {
    await ioConsumerChecks(h, node);
  }
  // Leave the node as it was found: freshly reset.
  await c301.resetNode(h, node).catch(() => {});
}

async function main() {
  const a = args(process.argv);
  const h = await Harness.open(a.bus);
  // Until its first heartbeat nobody on the bus knows this node: give the hellos a moment.
  await new Promise((r) => setTimeout(r, 200));
  h.heartbeat(50);
  try {
    for (const node of a.drives) await checkNode(h, node, true);
    for (const node of a.io) await checkNode(h, node, false);
  } finally {
    await h.close();
  }
  const { passed, failed } = h.summary();
  console.log(`${passed} passed, ${failed} failed`);
  process.exitCode = failed === 0 && passed > 0 ? 0 : 1;
}

main().catch((e) => {
  console.error(`conformance: ${e.stack || e}`);
  process.exitCode = 2;
});
