// The heartbeat consumer's reaction (CiA 301 0x1016, 0x1029; CiA 402 0x6007, 0x605A; CiA 401
// 0x6206/0x6207): with the master's heartbeat (node 0x7F) consumed and then stopped, a drive in
// operation enabled quick-stops (0x6007 = 3) or goes to fault (0x6007 = 1), every node sends
// EMCY 0x8130 with the communication bit of its error register, records 0x8130 in 0x1003, and
// goes pre-operational; a fault is reset by SDO (controlword bit 7 rising). Timings against the
// master's last heartbeat as the bus log has it.
'use strict';

const { expect, hex, u8, u16, u32, i16 } = require('./harness');
const { NMT_STATE, HEARTBEAT_MS } = require('./checks_301');
const { cspSetup, enableByRpdo, SYNC_MS, MASK } = require('./checks_402_motion');
const { sleep } = require('../support');

const MASTER_HEARTBEAT_MS = 50;
const CONSUMER_MS = 150;
const SLACK_MS = 60; // the bus log's own latency on a loaded machine

/** Consumes the master's heartbeat with 150 ms; a communication error → pre-operational. */
async function watchMaster(h, node) {
  h.heartbeat(MASTER_HEARTBEAT_MS);
  await h.write(node, 0x1016, 1, u32(((0x7f << 16) | CONSUMER_MS) >>> 0));
  await h.write(node, 0x1029, 1, u8(0));
  await sleep(3 * MASTER_HEARTBEAT_MS); // armed by the first heartbeat
}

/** The master goes silent: no heartbeat, no SYNC, no RPDO. The time of its last heartbeat. */
async function silenceMaster(h, rpdo) {
  h.heartbeat(0);
  if (rpdo) rpdo.off();
  h.stopSync();
  await sleep(5);
  const own = h.log.filter((f) => f.own && f.id === 0x77f);
  return own.length ? own[own.length - 1].t : 0;
}

/**
 * The drive as a master runs it: PDOs mapped, CSP, operational, SYNC with RPDO1 every cycle,
 * enabled by RPDO (operation enabled on TPDO1); the master's heartbeat consumed.
 */
async function enabledUnderMaster(h, node, setup) {
  const rpdo = await cspSetup(h, node);
  setup.rpdo = rpdo;
  await watchMaster(h, node);
  const actual = (await h.read(node, 0x6064)).readInt32LE(0);
  rpdo.set(0x0000, actual);
  rpdo.on();
  h.startSync(SYNC_MS);
  h.nmt('start', node);
  expect(await h.waitHeartbeat(node, NMT_STATE.operational, 3 * HEARTBEAT_MS), 'not operational after NMT start');
  const t = await enableByRpdo(h, node, rpdo, actual);
  expect(t && (t.sw & MASK) === 0x0027, `not operation enabled (TPDO1 statusword ${t && hex(t.sw)})`);
  setup.ok = true;
}

/** A check that needs its set-up to have succeeded. */
function after(setup, fn) {
  return () => {
    expect(setup.ok, 'not reached: the set-up failed');
    return fn();
  };
}

/** The node's EMCY 0x8130 after the master went silent; checked for time and error register. */
async function expectLossEmcy(h, node, lastHeartbeat, mark) {
  const emcy = await h.waitFrame((f) => f.id === 0x80 + node && f.data.length === 8 && f.data.readUInt16LE(0) === 0x8130, CONSUMER_MS + 1000, mark);
  expect(emcy, `no EMCY 0x8130 (heartbeat consumer) within ${CONSUMER_MS + 1000} ms of the master's last heartbeat`);
  const after = emcy.t - lastHeartbeat;
  expect(after >= CONSUMER_MS - 5 && after <= CONSUMER_MS + SLACK_MS, `EMCY ${after.toFixed(1)} ms after the last heartbeat; consumer time ${CONSUMER_MS} ms`);
  expect(emcy.data[2] & 0x10, `EMCY error register ${hex(emcy.data[2], 2)}: bit 4 (communication) clear`);
  return emcy;
}

async function driveQuickStopChecks(h, node) {
  const p = `${node}.consumer.quick_stop`;
  const setup = { ok: false };
  await h.write(node, 0x6007, 0, i16(3));
  await h.write(node, 0x605a, 0, i16(2));
  await h.check(`${p}.setup_operation_enabled`, () => enabledUnderMaster(h, node, setup));
  const mark = h.mark();
  const last = await silenceMaster(h, setup.rpdo);
  await h.check(`${p}.emcy_0x8130_at_consumer_time`, after(setup, () => expectLossEmcy(h, node, last, mark)));
  await h.check(`${p}.pre_operational_0x1029_0`, after(setup, async () => {
    expect(await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS, mark), 'no pre-operational heartbeat after the loss');
  }));
  await h.check(`${p}.ends_switch_on_disabled_0x605a_2`, after(setup, async () => {
    const sw = await h.pollUntil(() => h.readU16(node, 0x6041), (v) => (v & 0x4f) === 0x40, 2000);
    expect((sw & 0x4f) === 0x40, `statusword ${hex(sw)} 2 s after the loss; expected switch on disabled`);
  }));
  await h.check(`${p}.error_register_0x1001_communication`, after(setup, async () => {
    const reg = await h.readU8(node, 0x1001);
    expect(reg & 0x10, `0x1001 = ${hex(reg, 2)}`);
  }));
  await h.check(`${p}.error_history_0x1003_0x8130`, after(setup, async () => {
    const count = await h.readU8(node, 0x1003, 0);
    expect(count >= 1, `0x1003:00 = ${count}`);
    const newest = await h.readU32(node, 0x1003, 1);
    expect((newest & 0xffff) === 0x8130, `0x1003:01 = ${hex(newest, 8)}`);
  }));
  await h.check(`${p}.error_reset_emcy_when_heard_again`, after(setup, async () => {
    const again = h.mark();
    h.heartbeat(MASTER_HEARTBEAT_MS);
    const reset = await h.waitFrame((f) => f.id === 0x80 + node && f.data.length === 8 && f.data.readUInt16LE(0) === 0x0000, 1000, again);
    expect(reset, 'no EMCY 0x0000 (error reset) once the master is heard again');
  }));
  h.heartbeat(MASTER_HEARTBEAT_MS);
}

async function driveFaultChecks(h, node) {
  const p = `${node}.consumer.fault`;
  const setup = { ok: false };
  await h.write(node, 0x6007, 0, i16(1));
  await h.check(`${p}.setup_operation_enabled`, () => enabledUnderMaster(h, node, setup));
  const mark = h.mark();
  const last = await silenceMaster(h, setup.rpdo);
  await h.check(`${p}.emcy_on_fault`, after(setup, () => expectLossEmcy(h, node, last, mark)));
  let faulted = false;
  await h.check(`${p}.statusword_fault_0x6007_1`, after(setup, async () => {
    const sw = await h.pollUntil(() => h.readU16(node, 0x6041), (v) => (v & 0x4f) === 0x08, 2000);
    expect((sw & 0x4f) === 0x08, `statusword ${hex(sw)}; expected fault (0x0008 under 0x004F)`);
    faulted = true;
  }));
  await h.check(`${p}.error_register_0x1001_set`, after(setup, async () => {
    expect((await h.readU8(node, 0x1001)) !== 0, '0x1001 = 0 in fault');
  }));
  await h.check(`${p}.fault_reset_0x0080_by_sdo`, after(setup, async () => {
    expect(faulted, 'not reached: the drive was not in fault');
    // As a master recovers a node: its heartbeat back, NMT start, SYNC; then the fault reset.
    h.heartbeat(MASTER_HEARTBEAT_MS);
    await sleep(2 * MASTER_HEARTBEAT_MS);
    h.nmt('start', node);
    h.startSync(SYNC_MS);
    expect(await h.waitHeartbeat(node, NMT_STATE.operational, 3 * HEARTBEAT_MS), 'not operational after NMT start');
    await h.write(node, 0x6040, 0, u16(0x0000));
    await h.write(node, 0x6040, 0, u16(0x0080));
    const sw = await h.pollUntil(() => h.readU16(node, 0x6041), (v) => (v & 0x4f) === 0x40, 500);
    h.stopSync();
    expect((sw & 0x4f) === 0x40, `statusword ${hex(sw)} after the fault reset; expected switch on disabled`);
  }));
  h.stopSync();
  h.heartbeat(MASTER_HEARTBEAT_MS);
  await h.write(node, 0x6007, 0, i16(3));
  await h.write(node, 0x1016, 1, u32(0));
}

async function ioConsumerChecks(h, node) {
  const p = `${node}.consumer.outputs`;
  const setup = { ok: true };
  h.nmt('start', node);
  await h.waitHeartbeat(node, NMT_STATE.operational, 3 * HEARTBEAT_MS);
  await h.write(node, 0x6206, 1, u8(1));
  await h.write(node, 0x6207, 1, u8(0));
  await watchMaster(h, node);
  const mark = h.mark();
  const last = await silenceMaster(h);
  await h.check(`${p}.emcy_0x8130_at_consumer_time`, after(setup, () => expectLossEmcy(h, node, last, mark)));
  await h.check(`${p}.pre_operational_0x1029_0`, async () => {
    expect(await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS, mark), 'no pre-operational heartbeat after the loss');
  });
  await h.check(`${p}.error_history_0x1003_0x8130`, async () => {
    const newest = await h.readU32(node, 0x1003, 1);
    expect((newest & 0xffff) === 0x8130, `0x1003:01 = ${hex(newest, 8)}`);
  });
  h.heartbeat(MASTER_HEARTBEAT_MS);
  await sleep(2 * MASTER_HEARTBEAT_MS);
  await h.write(node, 0x1016, 1, u32(0));
}

module.exports = { driveQuickStopChecks, driveFaultChecks, ioConsumerChecks };
