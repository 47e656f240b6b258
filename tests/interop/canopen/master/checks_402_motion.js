// CiA 402 motion checks: the power state machine driven by SDO in each NMT state in which SDO
// works, with and without SYNC (eight transitions each, read on 0x6041 masked with 0x006F), and
// cyclic synchronous position by PDO: one TPDO per SYNC and none outside operational, enable by
// RPDO, statusword bit 12 ("drive follows the command value"), the position following a ramped
// target, the velocity it reports, and disabling by RPDO.
'use strict';

const { expect, fail, hex, u8, u16, u32, i8, DataType } = require('./harness');
const { mapPdo, driveMappings, NMT_STATE, HEARTBEAT_MS } = require('./checks_301');
const { sleep } = require('../support');

const SYNC_MS = 10;
const MASK = 0x006f;
const SWITCH_ON_DISABLED = 0x0040; // under mask 0x004F
const TRANSITIONS = [
  ['shutdown', 0x0006, 0x0021],
  ['switch_on', 0x0007, 0x0023],
  ['enable_operation', 0x000f, 0x0027],
  ['disable_operation', 0x0007, 0x0023],
  ['enable_operation_again', 0x000f, 0x0027],
  ['shutdown_from_enabled_via_switched_on', 0x0006, 0x0021],
  ['enable_straight_from_ready_to_switch_on', 0x000f, 0x0027],
  ['shutdown_from_operation_enabled', 0x0006, 0x0021],
];
const STATE_MS = 250;

const statusword = async (h, node) => h.readU16(node, 0x6041);

/** Switch on disabled by SDO (disable voltage, and a fault reset first when in fault). */
async function toSwitchOnDisabled(h, node) {
  let sw = await statusword(h, node);
  if ((sw & 0x4f) === 0x08) {
    await h.write(node, 0x6040, 0, u16(0x0000));
    await h.write(node, 0x6040, 0, u16(0x0080));
  }
  await h.write(node, 0x6040, 0, u16(0x0000));
  sw = await h.pollUntil(() => statusword(h, node), (v) => (v & 0x4f) === SWITCH_ON_DISABLED, STATE_MS);
  expect((sw & 0x4f) === SWITCH_ON_DISABLED, `statusword ${hex(sw)} after disable voltage; expected switch on disabled (0x0040 under 0x004F)`);
}

async function powerStateMachine(h, node, condition) {
  const p = `${node}.cia402.${condition}`;
  let ready = false;
  await h.check(`${p}.switch_on_disabled_by_disable_voltage`, async () => {
    await toSwitchOnDisabled(h, node);
    ready = true;
  });
  for (const [name, controlword, expected] of TRANSITIONS) {
    await h.check(`${p}.${name}`, async () => {
      expect(ready, 'not reached: an earlier transition failed');
      await h.write(node, 0x6040, 0, u16(controlword));
      const sw = await h.pollUntil(() => statusword(h, node), (v) => (v & MASK) === expected, STATE_MS);
      if ((sw & MASK) !== expected) {
        ready = false;
        fail(`controlword ${hex(controlword)}: statusword ${hex(sw)} (${hex(sw & MASK)} under 0x006F); expected ${hex(expected)} within ${STATE_MS} ms`);
      }
    });
  }
  await toSwitchOnDisabled(h, node).catch(() => {});
}

/** The power state machine by SDO in pre-operational (no SYNC, SYNC) and operational (no SYNC). */
async function powerChecks(h, node) {
  h.nmt('pre_operational', node);
  await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS);
  await h.write(node, 0x6060, 0, i8(8));
  await powerStateMachine(h, node, 'pre_op_no_sync');
  h.startSync(SYNC_MS);
  await powerStateMachine(h, node, 'pre_op_sync');
  h.stopSync();
  h.nmt('start', node);
  await h.waitHeartbeat(node, NMT_STATE.operational, 3 * HEARTBEAT_MS);
  await powerStateMachine(h, node, 'operational_no_sync');
  h.nmt('pre_operational', node);
  await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS);
}

/** TPDO frames of `cobId` per SYNC the master sent, from `mark`. */
function perSync(h, mark, cobId) {
  const frames = h.since(mark);
  const syncs = frames.filter((f) => f.id === 0x80 && f.own).length;
  const tpdos = frames.filter((f) => f.id === cobId);
  return { syncs, tpdos };
}

/** Sets up CSP by PDO: RPDO1/TPDO1/TPDO2 mapped (type 1), mode 8, cycle period, operational. */
async function cspSetup(h, node) {
  const maps = driveMappings(node);
  for (const [comm, cob, entries] of Object.values(maps)) await mapPdo(h, node, comm, cob, entries, 1);
  await h.write(node, 0x6060, 0, i8(8));
  await h.write(node, 0x1006, 0, u32(SYNC_MS * 1000));
  if (await h.has(node, 0x60c2, 1)) {
    await h.write(node, 0x60c2, 1, u8(SYNC_MS));
    await h.write(node, 0x60c2, 2, i8(-3));
  }
  const rpdo = h.rpdo(0x200 + node, [DataType.UNSIGNED16, DataType.INTEGER32]);
  return rpdo;
}

/** The newest TPDO1 of `node` on the bus: statusword and position actual. */
function lastTpdo1(h, node) {
  for (let i = h.log.length - 1; i >= 0; --i) {
    const f = h.log[i];
    if (f.id === 0x180 + node && f.data.length >= 6) return { sw: f.data.readUInt16LE(0), pos: f.data.readInt32LE(2) };
  }
  return null;
}

/** Steps the drive to operation enabled by RPDO1, waiting on TPDO1 after each controlword. */
async function enableByRpdo(h, node, rpdo, target) {
  const steps = [[0x0000, 0x004f, 0x0040], [0x0006, MASK, 0x0021], [0x0007, MASK, 0x0023], [0x000f, MASK, 0x0027]];
  for (const [cw, mask, want] of steps) {
    rpdo.set(cw, target);
    const deadline = Date.now() + 500;
    let t = lastTpdo1(h, node);
    while (!(t && (t.sw & mask) === want) && Date.now() < deadline) {
      await sleep(SYNC_MS);
      t = lastTpdo1(h, node);
    }
  }
  await sleep(3 * SYNC_MS);
  return lastTpdo1(h, node);
}

async function cspChecks(h, node) {
  const p = `${node}.csp`;
  const rpdo = await cspSetup(h, node);
  const actual = (await h.read(node, 0x6064)).readInt32LE(0);
  rpdo.set(0x0000, actual);
  rpdo.on();
  h.startSync(SYNC_MS);
  await h.check(`${p}.no_tpdo_in_pre_operational`, async () => {
    const mark = h.mark();
    await sleep(20 * SYNC_MS);
    const { syncs, tpdos } = perSync(h, mark, 0x180 + node);
    expect(syncs >= 5 && tpdos.length === 0, `${tpdos.length} TPDO1 for ${syncs} SYNC while pre-operational`);
  });
  h.nmt('start', node);
  await h.waitHeartbeat(node, NMT_STATE.operational, 3 * HEARTBEAT_MS);
  await sleep(3 * SYNC_MS);
  await h.check(`${p}.0x6061_8_after_0x6060_8`, async () => {
    const shown = await h.pollUntil(() => h.readI8(node, 0x6061), (v) => v === 8, 200);
    expect(shown === 8, `0x6061 = ${shown} in operational with SYNC after 0x6060 = 8`);
  });
  for (const [name, cobId, bytes] of [['tpdo1', 0x180 + node, 6], ['tpdo2', 0x280 + node, 6]]) {
    await h.check(`${p}.${name}_once_per_sync`, async () => {
      const mark = h.mark();
      await sleep(50 * SYNC_MS);
      const { syncs, tpdos } = perSync(h, mark, cobId);
      expect(Math.abs(tpdos.length - syncs) <= 2, `${tpdos.length} ${hex(cobId, 3)} for ${syncs} SYNC`);
      const wrong = tpdos.filter((f) => f.data.length !== bytes);
      expect(!wrong.length, `${wrong.length} frames of ${wrong[0] && wrong[0].data.length} bytes; mapped ${bytes}`);
    });
  }
  await h.check(`${p}.enable_by_rpdo`, async () => {
    const t = await enableByRpdo(h, node, rpdo, actual);
    expect(t && (t.sw & MASK) === 0x0027, `TPDO1 statusword ${t && hex(t.sw)}; expected operation enabled (0x0027)`);
  });
  await h.check(`${p}.statusword_bit12_follows_command`, async () => {
    await sleep(5 * SYNC_MS);
    const t = lastTpdo1(h, node);
    expect(t && (t.sw & 0x1000), `statusword ${t && hex(t.sw)}: bit 12 (drive follows the command value) clear in CSP, operation enabled`);
  });
  const start = (lastTpdo1(h, node) || { pos: actual }).pos;
  const stroke = 1000; // µm
  await h.check(`${p}.position_follows_target_per_sync`, async () => {
    const steps = 50;
    for (let i = 1; i <= steps; ++i) {
      rpdo.set(0x000f, start + Math.round((stroke * i) / steps));
      await sleep(SYNC_MS);
    }
    await sleep(1500);
    const t = lastTpdo1(h, node);
    expect(t, 'no TPDO1');
    expect(Math.abs(t.pos - (start + stroke)) <= 100, `position ${t.pos} µm, target ${start + stroke} µm (from ${start})`);
  });
  await h.check(`${p}.velocity_actual_while_moving`, async () => {
    const mark = h.mark();
    for (let i = 1; i <= 50; ++i) {
      rpdo.set(0x000f, start + stroke - Math.round((stroke * i) / 50));
      await sleep(SYNC_MS);
    }
    const v = h.since(mark, (f) => f.id === 0x280 + node && f.data.length >= 6).map((f) => f.data.readInt32LE(2));
    expect(v.length && Math.min(...v) < -200, `velocity actual ${v.length ? Math.min(...v) : 'none'} µm/s moving back at about -2000 µm/s`);
    await sleep(1000);
  });
  await h.check(`${p}.disable_by_rpdo`, async () => {
    const pos = (lastTpdo1(h, node) || { pos: start }).pos;
    rpdo.set(0x0006, pos);
    await sleep(10 * SYNC_MS);
    const t = lastTpdo1(h, node);
    expect(t && (t.sw & MASK) === 0x0021, `statusword ${t && hex(t.sw)} after controlword 0x0006; expected 0x0021`);
  });
  await h.check(`${p}.no_tpdo_in_stopped`, async () => {
    h.nmt('stop', node);
    await h.waitHeartbeat(node, NMT_STATE.stopped, 3 * HEARTBEAT_MS);
    const mark = h.mark();
    await sleep(20 * SYNC_MS);
    const { syncs, tpdos } = perSync(h, mark, 0x180 + node);
    expect(syncs >= 5 && tpdos.length === 0, `${tpdos.length} TPDO1 for ${syncs} SYNC while stopped`);
  });
  rpdo.off();
  h.stopSync();
  h.nmt('pre_operational', node);
  await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS);
}

module.exports = { powerChecks, cspChecks, cspSetup, enableByRpdo, lastTpdo1, toSwitchOnDisabled, SYNC_MS, MASK };
