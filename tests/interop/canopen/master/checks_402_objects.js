// CiA 402 object checks for a cyclic-synchronous-position drive: the objects such a drive has
// (with their types, by size), the value checks (abort 0x06090030 for a mode or option the drive
// does not have, the mode display unchanged), 0x6061 = 8 after 0x6060 = 8, and the objects the
// safety design needs (SPEC §5: 0x1016, 0x1029, 0x6007, 0x605A, the load cell 0x2100). The I/O
// node's CiA 401 objects likewise.
'use strict';

const { expect, fail, hex, u16, i16, i8 } = require('./harness');
const { expectAbort } = require('./checks_301');

const VALUE_RANGE = 0x06090030;
// Mode 0x6060 values that are refused because they are out of range may also say so with
// "value too high/low" (CiA 301 0x06090031/32).
const VALUE_REFUSED = [VALUE_RANGE, 0x06090031, 0x06090032];

// [name, index, sub, bytes]: objects a CiA 402 CSP drive has (CiA 301/402), each read by SDO.
const DRIVE_OBJECTS = [
  ['cob_id_sync', 0x1005, 0, 4],
  ['cob_id_emcy', 0x1014, 0, 4],
  ['communication_cycle_period', 0x1006, 0, 4],
  ['hardware_version', 0x1009, 0, null],
  ['software_version', 0x100a, 0, null],
  ['error_history', 0x1003, 0, 1],
  ['consumer_heartbeat', 0x1016, 1, 4],
  ['error_behaviour', 0x1029, 1, 1],
  ['abort_connection_option', 0x6007, 0, 2],
  ['error_code', 0x603f, 0, 2],
  ['controlword', 0x6040, 0, 2],
  ['statusword', 0x6041, 0, 2],
  ['quick_stop_option', 0x605a, 0, 2],
  ['modes_of_operation', 0x6060, 0, 1],
  ['modes_of_operation_display', 0x6061, 0, 1],
  ['position_actual', 0x6064, 0, 4],
  ['velocity_actual', 0x606c, 0, 4],
  ['target_position', 0x607a, 0, 4],
  ['software_position_limit_min', 0x607d, 1, 4],
  ['software_position_limit_max', 0x607d, 2, 4],
  ['polarity', 0x607e, 0, 1],
  ['quick_stop_deceleration', 0x6085, 0, 4],
  ['profile_deceleration', 0x6084, 0, 4],
  ['interpolation_time_period_value', 0x60c2, 1, 1],
  ['interpolation_time_index', 0x60c2, 2, 1],
  ['home_offset', 0x607c, 0, 4],
  ['homing_method', 0x6098, 0, 1],
  ['homing_speed_switch', 0x6099, 1, 4],
  ['homing_speed_zero', 0x6099, 2, 4],
  ['homing_acceleration', 0x609a, 0, 4],
  ['supported_drive_modes', 0x6502, 0, 4],
  ['load_cell_force', 0x2100, 0, 2],
];

const IO_OBJECTS = [
  ['consumer_heartbeat', 0x1016, 1, 4],
  ['error_behaviour', 0x1029, 1, 1],
  ['read_inputs_8bit', 0x6000, 1, 1],
  ['write_outputs_8bit', 0x6200, 1, 1],
  ['error_mode_outputs', 0x6206, 1, 1],
  ['error_value_outputs', 0x6207, 1, 1],
];

async function objectChecks(h, node, isDrive) {
  for (const [name, index, sub, bytes] of isDrive ? DRIVE_OBJECTS : IO_OBJECTS) {
    await h.check(`${node}.object.${hex(index)}_${sub}_${name}`, async () => {
      const code = await h.abortOf(h.read(node, index, sub));
      if (code !== null) fail(`${hex(index)}:${sub.toString(16).padStart(2, '0')} aborts ${hex(code, 8)}`);
      const b = await h.read(node, index, sub);
      if (bytes !== null) expect(b.length === bytes, `${b.length} bytes; expected ${bytes}`);
      else expect(b.length > 0, 'empty');
    });
  }
  if (!isDrive) return;
  await h.check(`${node}.object.0x1005_is_0x80`, async () => {
    expect(((await h.readU32(node, 0x1005)) & 0x7ff) === 0x80, 'COB-ID SYNC is not 0x80');
  });
  await h.check(`${node}.object.0x1014_is_0x80_plus_node`, async () => {
    expect(((await h.readU32(node, 0x1014)) & 0x7ff) === 0x80 + node, 'COB-ID EMCY is not 0x80 + node id');
  });
  await h.check(`${node}.object.0x6502_has_csp`, async () => {
    const modes = await h.readU32(node, 0x6502);
    expect(modes & (1 << 7), `0x6502 = ${hex(modes, 8)}: bit 7 (cyclic synchronous position) clear`);
  });
  await h.check(`${node}.object.factor_group`, async () => {
    const feed = (await h.has(node, 0x6092, 1)) && (await h.has(node, 0x6092, 2));
    const gear = (await h.has(node, 0x6091, 1)) && (await h.has(node, 0x6091, 2));
    const encoder = (await h.has(node, 0x608f, 1)) && (await h.has(node, 0x608f, 2));
    expect(feed && (gear || encoder), `feed constant 0x6092 ${feed ? 'present' : 'absent'}, gear ratio 0x6091 ${gear ? 'present' : 'absent'}, encoder 0x608F ${encoder ? 'present' : 'absent'}`);
  });
}

async function valueChecks(h, node) {
  const p = `${node}.value`;
  await h.check(`${p}.0x6061_8_after_0x6060_8_without_sync`, async () => {
    await h.write(node, 0x6060, 0, i8(8));
    const shown = await h.pollUntil(() => h.readI8(node, 0x6061), (v) => v === 8, 200);
    expect(shown === 8, `0x6061 = ${shown} after 0x6060 = 8`);
  });
  await h.check(`${p}.0x6060_99_refused`, async () => {
    await expectAbort(h, h.write(node, 0x6060, 0, i8(99)), VALUE_REFUSED, '0x6060 = 99 (no such mode)');
    const shown = await h.readI8(node, 0x6061);
    expect(shown === 8, `0x6061 = ${shown}; it must keep 8`);
  });
  const homing = await h.has(node, 0x6098, 0);
  await h.check(`${p}.0x6060_6_homing_${homing ? 'accepted' : 'refused'}`, async () => {
    if (homing) {
      await h.write(node, 0x6060, 0, i8(6));
      const shown = await h.pollUntil(() => h.readI8(node, 0x6061), (v) => v === 6, 200);
      await h.write(node, 0x6060, 0, i8(8));
      expect(shown === 6, `0x6061 = ${shown} after 0x6060 = 6, with the homing objects there`);
    } else {
      await expectAbort(h, h.write(node, 0x6060, 0, i8(6)), VALUE_REFUSED, '0x6060 = 6 without 0x6098');
    }
  });
  const pp = (await h.has(node, 0x6081, 0)) && (await h.has(node, 0x6083, 0));
  await h.check(`${p}.0x6060_1_profile_position_${pp ? 'accepted' : 'refused'}`, async () => {
    if (pp) {
      await h.write(node, 0x6060, 0, i8(1));
      const shown = await h.pollUntil(() => h.readI8(node, 0x6061), (v) => v === 1, 200);
      await h.write(node, 0x6060, 0, i8(8));
      expect(shown === 1, `0x6061 = ${shown} after 0x6060 = 1, with 0x6081/0x6083 there`);
    } else {
      await expectAbort(h, h.write(node, 0x6060, 0, i8(1)), VALUE_REFUSED, '0x6060 = 1 without 0x6081/0x6083');
    }
    const shown = await h.readI8(node, 0x6061);
    expect(shown === 8, `0x6061 = ${shown} afterwards; expected 8`);
  });
  await h.check(`${p}.0x6007_9_refused`, async () => {
    const before = (await h.read(node, 0x6007)).readInt16LE(0);
    await expectAbort(h, h.write(node, 0x6007, 0, i16(9)), VALUE_REFUSED, '0x6007 = 9 (an undefined abort connection option)');
    const after = (await h.read(node, 0x6007)).readInt16LE(0);
    expect(after === before, `0x6007 changed from ${before} to ${after}`);
  });
  await h.check(`${p}.0x6007_3_accepted`, async () => {
    await h.write(node, 0x6007, 0, i16(3));
    expect((await h.read(node, 0x6007)).readInt16LE(0) === 3, '0x6007 does not read 3');
  });
  await h.check(`${p}.0x605a_2_accepted`, async () => {
    await h.write(node, 0x605a, 0, i16(2));
    expect((await h.read(node, 0x605a)).readInt16LE(0) === 2, '0x605A does not read 2');
  });
  await h.check(`${p}.0x1017_0_accepted_then_silent`, async () => {
    await h.write(node, 0x1017, 0, u16(0));
    const mark = h.mark();
    await new Promise((r) => setTimeout(r, 300));
    const beats = h.since(mark, (f) => f.id === 0x700 + node).length;
    await h.write(node, 0x1017, 0, u16(100));
    expect(beats === 0, `${beats} heartbeats in 300 ms with 0x1017 = 0 (producer off)`);
  });
}

module.exports = { objectChecks, valueChecks, DRIVE_OBJECTS, IO_OBJECTS };
