// CiA 301 checks for any node (drive or I/O): NMT with boot-up, the heartbeat producer across
// resets, identity, expedited and segmented SDO and their aborts, and the PDO communication and
// mapping records (sub-indices 0, 3, 5; the 64-bit limit; no mapping change while a PDO is
// valid; a mapping reads back as written). Written from the standard, not from any node's source.
'use strict';

const { expect, fail, hex, u8, u16, u32 } = require('./harness');
const { sleep } = require('../support');

const NMT_STATE = { boot_up: 0x00, stopped: 0x04, operational: 0x05, pre_operational: 0x7f };
const BOOT_UP_MS = 2000;
const HEARTBEAT_MS = 100;

function mapEntry(index, sub, bits) {
  return ((index << 16) | (sub << 8) | bits) >>> 0;
}

/** The abort code of `transfer`, required to be one of `codes`. */
async function expectAbort(h, transfer, codes, what) {
  const code = await h.abortOf(transfer);
  if (code === null) fail(`${what}: accepted without an abort; expected ${codes.map((c) => hex(c, 8)).join(' or ')}`);
  expect(codes.includes(code), `${what}: abort ${hex(code, 8)}; expected ${codes.map((c) => hex(c, 8)).join(' or ')}`);
}

/** Resets the node and waits for its boot-up message; the node is pre-operational after it. */
async function resetNode(h, node, command = 'reset_node') {
  const mark = h.mark();
  h.nmt(command, node);
  const boot = await h.waitHeartbeat(node, NMT_STATE.boot_up, BOOT_UP_MS, mark);
  expect(boot, `no boot-up message (0x${(0x700 + node).toString(16)} 00) within ${BOOT_UP_MS} ms of NMT ${command}`);
  expect(boot.data.length === 1, `boot-up message of ${boot.data.length} bytes; CiA 301 has 1`);
  await h.write(node, 0x1017, 0, u16(HEARTBEAT_MS));
}

/** Heartbeat intervals of `node` over at least `count` periods, in ms. */
async function heartbeatIntervals(h, node, count) {
  await sleep(HEARTBEAT_MS * 1.5); // the producer restarts its period when 0x1017 is written
  const mark = h.mark();
  await sleep(HEARTBEAT_MS * (count + 1.5));
  const beats = h.since(mark, (f) => f.id === 0x700 + node && !f.own);
  return beats.slice(1, count + 1).map((b, i) => b.t - beats[i].t);
}

async function nmtChecks(h, node) {
  const p = `${node}.nmt`;
  await h.check(`${p}.reset_node_boot_up`, () => resetNode(h, node, 'reset_node'));
  await h.check(`${p}.pre_operational_after_boot_up`, async () => {
    const hb = await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS);
    expect(hb, 'no heartbeat saying pre-operational (0x7F) after the boot-up');
  });
  await h.check(`${p}.reset_communication_boot_up`, () => resetNode(h, node, 'reset_communication'));
  await h.check(`${p}.reset_communication_restores_0x1017`, async () => {
    const before = await h.readU16(node, 0x1017);
    expect(before === HEARTBEAT_MS, `0x1017 reads ${before} after writing ${HEARTBEAT_MS}`);
    const mark = h.mark();
    h.nmt('reset_communication', node);
    expect(await h.waitHeartbeat(node, 0, BOOT_UP_MS, mark), 'no boot-up after reset communication');
    const after = await h.readU16(node, 0x1017);
    const defaults = after !== HEARTBEAT_MS || (await (async () => {
      // A node whose power-on value happens to be ours: change it and reset again.
      await h.write(node, 0x1017, 0, u16(HEARTBEAT_MS + 50));
      const m2 = h.mark();
      h.nmt('reset_communication', node);
      expect(await h.waitHeartbeat(node, 0, BOOT_UP_MS, m2), 'no boot-up after reset communication');
      return (await h.readU16(node, 0x1017)) === HEARTBEAT_MS;
    })());
    expect(defaults, '0x1017 kept the written value across reset communication (a communication parameter: back to its power-on value)');
    await h.write(node, 0x1017, 0, u16(HEARTBEAT_MS));
  });
  await h.check(`${p}.heartbeat_producer_0x1017_after_resets`, async () => {
    const intervals = await heartbeatIntervals(h, node, 5);
    expect(intervals.length === 5, `${intervals.length} heartbeat intervals in ${HEARTBEAT_MS * 7} ms`);
    const bad = intervals.filter((d) => d < HEARTBEAT_MS * 0.6 || d > HEARTBEAT_MS * 1.6);
    expect(!bad.length, `heartbeat intervals ${intervals.map((d) => d.toFixed(0)).join(', ')} ms for 0x1017 = ${HEARTBEAT_MS}`);
  });
  for (const [command, state] of [['start', 'operational'], ['stop', 'stopped'], ['pre_operational', 'pre_operational'], ['start', 'operational'], ['pre_operational', 'pre_operational']]) {
    await h.check(`${p}.${command}_heartbeat_says_${state}`, async () => {
      const mark = h.mark();
      h.nmt(command, node);
      const hb = await h.waitHeartbeat(node, NMT_STATE[state], 3 * HEARTBEAT_MS, mark);
      expect(hb, `no heartbeat saying ${state} (${hex(NMT_STATE[state], 2)}) after NMT ${command}`);
    });
  }
  await h.check(`${p}.stopped_no_sdo`, async () => {
    const mark = h.mark();
    h.nmt('stop', node);
    expect(await h.waitHeartbeat(node, NMT_STATE.stopped, 3 * HEARTBEAT_MS, mark), 'not stopped');
    const code = await h.abortOf(h.read(node, 0x1000, 0, 150));
    expect(code === 0x05040000, code === null ? 'answered an SDO upload while stopped' : `abort ${hex(code, 8)} while stopped (CiA 301: no SDO in stopped)`);
    h.nmt('pre_operational', node);
    expect(await h.waitHeartbeat(node, NMT_STATE.pre_operational, 3 * HEARTBEAT_MS), 'not pre-operational again');
  });
}

async function sdoChecks(h, node, isDrive) {
  const p = `${node}.sdo`;
  await h.check(`${p}.expedited_upload_0x1000`, async () => {
    const mark = h.mark();
    const type = await h.read(node, 0x1000);
    expect(type.length === 4, `0x1000 gave ${type.length} bytes`);
    const answer = h.since(mark, (f) => f.id === 0x580 + node)[0];
    expect(answer && (answer.data[0] & 0xe2) === 0x42, `answer ${answer && answer.data.toString('hex')} is not an expedited upload response`);
  });
  await h.check(`${node}.identity.device_type_0x1000`, async () => {
    const type = await h.readU32(node, 0x1000);
    const profile = isDrive ? 402 : 401;
    expect((type & 0xffff) === profile, `device type ${hex(type, 8)}: profile ${type & 0xffff}, expected CiA ${profile}`);
  });
  await h.check(`${node}.identity.0x1018`, async () => {
    const highest = await h.readU8(node, 0x1018, 0);
    expect(highest >= 1 && highest <= 4, `0x1018:00 = ${highest}; CiA 301 has 1..4`);
    const vendor = await h.read(node, 0x1018, 1);
    expect(vendor.length === 4, `vendor id of ${vendor.length} bytes`);
    for (let sub = 2; sub <= highest; ++sub) expect((await h.read(node, 0x1018, sub)).length === 4, `0x1018:0${sub} not 4 bytes`);
  });
  await h.check(`${node}.identity.error_register_0x1001`, async () => {
    expect((await h.read(node, 0x1001)).length === 1, '0x1001 is not 1 byte');
  });
  await h.check(`${p}.segmented_upload_0x1008`, async () => {
    const mark = h.mark();
    const name = await h.read(node, 0x1008);
    expect(name.length > 4, `device name "${name}" (${name.length} bytes) too short to need a segmented transfer`);
    const answers = h.since(mark, (f) => f.id === 0x580 + node);
    expect((answers[0].data[0] & 0xe2) === 0x40, `initiate answer ${answers[0].data.toString('hex')} is not segmented`);
    expect(answers.length >= 1 + Math.ceil(name.length / 7), `${answers.length} answers for ${name.length} bytes`);
  });
  await h.check(`${p}.expedited_download_0x1017`, async () => {
    await h.write(node, 0x1017, 0, u16(HEARTBEAT_MS + 20));
    const v = await h.readU16(node, 0x1017);
    await h.write(node, 0x1017, 0, u16(HEARTBEAT_MS));
    expect(v === HEARTBEAT_MS + 20, `0x1017 reads ${v} after writing ${HEARTBEAT_MS + 20}`);
  });
  await h.check(`${p}.abort_unknown_object`, () => expectAbort(h, h.read(node, 0xc000, 0), [0x06020000], 'upload of 0xC000'));
  await h.check(`${p}.abort_unknown_sub_index`, () => expectAbort(h, h.read(node, 0x1018, 0x7f), [0x06090011], 'upload of 0x1018:7F'));
  await h.check(`${p}.abort_length_too_high`, () => expectAbort(h, h.write(node, 0x1017, 0, u32(HEARTBEAT_MS)), [0x06070010, 0x06070012], '4 bytes into 0x1017 (UNSIGNED16)'));
  await h.check(`${p}.abort_length_too_low`, () => expectAbort(h, h.write(node, 0x1017, 0, u8(HEARTBEAT_MS)), [0x06070010, 0x06070013], '1 byte into 0x1017 (UNSIGNED16)'));
  await h.check(`${p}.abort_read_only`, () => expectAbort(h, h.write(node, 0x1000, 0, u32(0x192)), [0x06010002], 'download to 0x1000'));
  await h.check(`${node}.heartbeat.producer_stays_after_aborts`, async () => {
    expect((await h.readU16(node, 0x1017)) === HEARTBEAT_MS, '0x1017 changed by a refused download');
  });
}

/** The PDO records the node has: {index, kind}, probing sub-index 1 (COB-ID). */
async function pdoRecords(h, node) {
  const found = [];
  for (const [base, kind] of [[0x1400, 'rpdo'], [0x1800, 'tpdo']]) {
    for (let n = 0; n < 4; ++n) if (await h.has(node, base + n, 1)) found.push({ index: base + n, kind });
  }
  return found;
}

async function pdoRecordChecks(h, node, isDrive) {
  const records = await pdoRecords(h, node);
  const required = isDrive ? [0x1400, 0x1800, 0x1801] : [0x1400, 0x1800];
  for (const index of required) {
    await h.check(`${node}.pdo.${hex(index)}_present`, () => expect(records.some((r) => r.index === index), `${hex(index)}:01 cannot be read`));
  }
  for (const { index, kind } of records) {
    const p = `${node}.pdo.${hex(index)}`;
    await h.check(`${p}.sub0_highest_sub_index`, async () => {
      const b = await h.read(node, index, 0);
      expect(b.length === 1, `sub-index 0 of ${b.length} bytes; UNSIGNED8`);
      expect(b[0] >= 2, `highest sub-index ${b[0]}; COB-ID and transmission type are mandatory`);
    });
    await h.check(`${p}.mapping_sub0_count`, async () => {
      const b = await h.read(node, index + 0x200, 0);
      expect(b.length === 1 && b[0] <= 64, `${hex(index + 0x200)}:00 = ${b.toString('hex')}`);
    });
    if (kind !== 'tpdo') continue;
    for (const [sub, what] of [[3, 'inhibit_time'], [5, 'event_timer']]) {
      await h.check(`${p}.sub${sub}_${what}`, async () => {
        const b = await h.read(node, index, sub);
        expect(b.length === 2, `${hex(index)}:0${sub} of ${b.length} bytes; UNSIGNED16`);
      });
    }
  }
}

/** Writes a PDO the CiA 301 way: invalid, count 0, entries, count, transmission type, valid. */
async function mapPdo(h, node, commIndex, cobId, entries, type = 1) {
  const mapIndex = commIndex + 0x200;
  await h.write(node, commIndex, 1, u32((cobId | 0x80000000) >>> 0));
  await h.write(node, mapIndex, 0, u8(0));
  for (let i = 0; i < entries.length; ++i) await h.write(node, mapIndex, i + 1, u32(entries[i]));
  await h.write(node, mapIndex, 0, u8(entries.length));
  await h.write(node, commIndex, 2, u8(type));
  await h.write(node, commIndex, 1, u32(cobId));
}

async function readMapping(h, node, mapIndex) {
  const count = await h.readU8(node, mapIndex, 0);
  const entries = [];
  for (let i = 1; i <= count; ++i) entries.push(await h.readU32(node, mapIndex, i));
  return entries;
}

function driveMappings(node) {
  return {
    rpdo1: [0x1400, 0x200 + node, [mapEntry(0x6040, 0, 16), mapEntry(0x607a, 0, 32)]],
    tpdo1: [0x1800, 0x180 + node, [mapEntry(0x6041, 0, 16), mapEntry(0x6064, 0, 32)]],
    tpdo2: [0x1801, 0x280 + node, [mapEntry(0x2100, 0, 16), mapEntry(0x606c, 0, 32)]],
  };
}

function ioMappings(node) {
  return {
    rpdo1: [0x1400, 0x200 + node, [mapEntry(0x6200, 1, 8)]],
    tpdo1: [0x1800, 0x180 + node, [mapEntry(0x6000, 1, 8)]],
  };
}

async function mappingChecks(h, node, isDrive) {
  const maps = isDrive ? driveMappings(node) : ioMappings(node);
  for (const [name, [comm, cobId, entries]] of Object.entries(maps)) {
    await h.check(`${node}.pdo.${name}_mapping_reads_back`, async () => {
      await mapPdo(h, node, comm, cobId, entries);
      const back = await readMapping(h, node, comm + 0x200);
      expect(back.length === entries.length && back.every((e, i) => e === entries[i]),
        `${hex(comm + 0x200)} reads back ${back.map((e) => hex(e, 8)).join(' ')}; written ${entries.map((e) => hex(e, 8)).join(' ')}`);
      const cob = await h.readU32(node, comm, 1);
      expect(cob === cobId, `${hex(comm)}:01 reads ${hex(cob, 8)}; written ${hex(cobId, 8)}`);
      expect((await h.readU8(node, comm, 2)) === 1, `${hex(comm)}:02 is not 1`);
    });
  }
  const [tComm, tCob, tEntries] = maps.tpdo1;
  await h.check(`${node}.pdo.no_mapping_change_while_valid`, async () => {
    // TPDO1 is valid (bit 31 of its COB-ID clear) after the check above.
    await expectAbort(h, h.write(node, tComm + 0x200, 0, u8(0)), [0x06010000, 0x06040043, 0x08000022, 0x06090030, 0x08000000, 0x08000020],
      `${hex(tComm + 0x200)}:00 = 0 while ${hex(tComm)}:01 = ${hex(tCob, 8)} (valid)`);
    expect((await h.readU8(node, tComm + 0x200, 0)) === tEntries.length, 'the mapping changed all the same');
  });
  if (isDrive) {
    await h.check(`${node}.pdo.map_96_bits_refused`, async () => {
      const map = tComm + 0x200;
      await h.write(node, tComm, 1, u32((tCob | 0x80000000) >>> 0));
      await h.write(node, map, 0, u8(0));
      const entries = [mapEntry(0x6064, 0, 32), mapEntry(0x606c, 0, 32), mapEntry(0x607a, 0, 32)];
      let code = null;
      for (let i = 0; i < entries.length && code === null; ++i) code = await h.abortOf(h.write(node, map, i + 1, u32(entries[i])));
      if (code === null) code = await h.abortOf(h.write(node, map, 0, u8(3)));
      await mapPdo(h, node, tComm, tCob, tEntries);
      expect(code !== null, '3 x 32 bits (96 > 64) accepted into one PDO');
      expect(code === 0x06040042, `abort ${hex(code, 8)}; expected 0x06040042 (mapped objects exceed the PDO length)`);
    });
  }
}

module.exports = { nmtChecks, sdoChecks, pdoRecordChecks, mappingChecks, mapPdo, readMapping, driveMappings, ioMappings, resetNode, expectAbort, mapEntry, NMT_STATE, HEARTBEAT_MS };
