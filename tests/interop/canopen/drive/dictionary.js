// The object dictionary of a node-canopen CiA 402 drive in cyclic synchronous position mode,
// written from CiA 301 and CiA 402 (not from any other node's source), with the load cell of
// SPEC §5 (0x2100, INTEGER16, 0.1 N) so that everything else about it is what the master expects.
// PDOs at power-on are the drive's own (CiA 402's predefined sets): RPDO1 controlword, RPDO2
// controlword + mode, TPDO1 statusword, TPDO2 statusword + mode display, TPDO3 statusword +
// position actual, TPDO4 statusword + velocity actual, all valid; the master maps what it uses
// and must switch the others off.
'use strict';

const { Eds, ObjectType, AccessType, DataType } = require('canopen');

const RO = AccessType.READ_ONLY;
const RW = AccessType.READ_WRITE;
const CONST = AccessType.CONSTANT;

/** Device type: CiA 402 in the low word, "servo drive" (0x0002) in the high word. */
const DEVICE_TYPE_DRIVE = 0x00020192;
/** 0x6502 bits: homing (5) and cyclic synchronous position (7). */
const SUPPORTED_MODES = (1 << 5) | (1 << 7);

function mapEntry(index, sub, bits) {
  return ((index << 16) | (sub << 8) | bits) >>> 0;
}

function variable(eds, index, name, dataType, defaultValue, accessType = RW, extra = {}) {
  return eds.addEntry(index, { parameterName: name, dataType, defaultValue, accessType, pdoMapping: false, ...extra });
}

/** A RECORD/ARRAY with sub-indices [name, dataType, default, access]; sub 0 = highest one. */
function record(eds, index, name, subs, objectType = ObjectType.RECORD) {
  const entry = eds.addEntry(index, { parameterName: name, objectType });
  subs.forEach(([subName, dataType, defaultValue, accessType = RW], i) => {
    if (subName === null) return;
    eds.addSubEntry(index, i + 1, { parameterName: subName, dataType, defaultValue, accessType });
  });
  entry.at(0).accessType = RO;
  return entry;
}

function pdo(eds, commIndex, cobId, entries, type) {
  const isTpdo = commIndex >= 0x1800;
  const subs = [
    ['COB-ID', DataType.UNSIGNED32, cobId],
    ['transmission type', DataType.UNSIGNED8, type],
    ['inhibit time', DataType.UNSIGNED16, 0],
    isTpdo ? ['reserved', DataType.UNSIGNED8, 0] : [null],
    ['event timer', DataType.UNSIGNED16, 0],
  ];
  if (isTpdo) subs.push(['SYNC start value', DataType.UNSIGNED8, 0]);
  record(eds, commIndex, `${isTpdo ? 'TPDO' : 'RPDO'} communication parameter`, subs);
  const mapping = record(eds, commIndex + 0x200, `${isTpdo ? 'TPDO' : 'RPDO'} mapping parameter`,
    Array.from({ length: 8 }, (_, i) => [`mapped object ${i + 1}`, DataType.UNSIGNED32, entries[i] || 0]));
  // Sub-index 0 of a mapping record is the number of mapped objects (CiA 301), writable.
  mapping.at(0).accessType = RW;
  mapping.at(0).raw = Buffer.from([entries.length]);
}

/** A new Eds for drive `node`. */
function driveDictionary(node) {
  const eds = new Eds({ vendorName: 'interop tests', productName: 'node-canopen CiA 402 drive' });
  for (const index of [0x1000, 0x1001, 0x1018]) eds.removeEntry(index); // node-canopen's placeholders
  variable(eds, 0x1000, 'Device type', DataType.UNSIGNED32, DEVICE_TYPE_DRIVE, CONST);
  variable(eds, 0x1001, 'Error register', DataType.UNSIGNED8, 0, RO);
  record(eds, 0x1003, 'Pre-defined error field',
    Array.from({ length: 8 }, (_, i) => [`standard error field ${i + 1}`, DataType.UNSIGNED32, 0, RO]), ObjectType.ARRAY);
  eds.getEntry(0x1003).at(0).accessType = RW; // writing 0 clears the history
  eds.getEntry(0x1003).at(0).raw = Buffer.from([0]);
  variable(eds, 0x1005, 'COB-ID SYNC', DataType.UNSIGNED32, 0x80);
  variable(eds, 0x1006, 'Communication cycle period', DataType.UNSIGNED32, 0);
  variable(eds, 0x1008, 'Manufacturer device name', DataType.VISIBLE_STRING, 'node-canopen CiA 402 CSP drive', CONST);
  variable(eds, 0x1009, 'Manufacturer hardware version', DataType.VISIBLE_STRING, 'hw 1.0', CONST);
  variable(eds, 0x100a, 'Manufacturer software version', DataType.VISIBLE_STRING, 'canopen 6.2.1', CONST);
  variable(eds, 0x1014, 'COB-ID EMCY', DataType.UNSIGNED32, 0x80 + node);
  record(eds, 0x1016, 'Consumer heartbeat time', [['consumer heartbeat time 1', DataType.UNSIGNED32, 0]], ObjectType.ARRAY);
  variable(eds, 0x1017, 'Producer heartbeat time', DataType.UNSIGNED16, 0);
  record(eds, 0x1018, 'Identity object', [
    ['Vendor-ID', DataType.UNSIGNED32, 0x00000000, RO],
    ['Product code', DataType.UNSIGNED32, 0x0402c5b0, RO],
    ['Revision number', DataType.UNSIGNED32, 0x00060201, RO],
    ['Serial number', DataType.UNSIGNED32, 0x1000 + node, RO],
  ]);
  record(eds, 0x1029, 'Error behaviour', [['communication error', DataType.UNSIGNED8, 0]], ObjectType.ARRAY);
  eds.addSdoServerParameter(0, 0x580 + node, 0x600 + node);

  // Manufacturer: the load cell at the leg's base (SPEC §5), 0.1 N.
  variable(eds, 0x2100, 'Load cell force', DataType.INTEGER16, 0, RO, { pdoMapping: true });

  // CiA 402.
  variable(eds, 0x603f, 'Error code', DataType.UNSIGNED16, 0, RO);
  variable(eds, 0x6007, 'Abort connection option code', DataType.INTEGER16, 1);
  variable(eds, 0x6040, 'Controlword', DataType.UNSIGNED16, 0, RW, { pdoMapping: true });
  variable(eds, 0x6041, 'Statusword', DataType.UNSIGNED16, 0, RO, { pdoMapping: true });
  variable(eds, 0x605a, 'Quick stop option code', DataType.INTEGER16, 2);
  variable(eds, 0x6060, 'Modes of operation', DataType.INTEGER8, 0, RW, { pdoMapping: true });
  variable(eds, 0x6061, 'Modes of operation display', DataType.INTEGER8, 0, RO, { pdoMapping: true });
  variable(eds, 0x6064, 'Position actual value', DataType.INTEGER32, 0, RO, { pdoMapping: true });
  variable(eds, 0x606c, 'Velocity actual value', DataType.INTEGER32, 0, RO, { pdoMapping: true });
  variable(eds, 0x607a, 'Target position', DataType.INTEGER32, 0, RW, { pdoMapping: true });
  variable(eds, 0x607c, 'Home offset', DataType.INTEGER32, 0);
  record(eds, 0x607d, 'Software position limit', [
    ['min position limit', DataType.INTEGER32, -60000],
    ['max position limit', DataType.INTEGER32, 60000],
  ], ObjectType.ARRAY);
  variable(eds, 0x607e, 'Polarity', DataType.UNSIGNED8, 0);
  variable(eds, 0x6084, 'Profile deceleration', DataType.UNSIGNED32, 500000);
  variable(eds, 0x6085, 'Quick stop deceleration', DataType.UNSIGNED32, 500000);
  record(eds, 0x6091, 'Gear ratio', [['motor revolutions', DataType.UNSIGNED32, 1], ['shaft revolutions', DataType.UNSIGNED32, 1]], ObjectType.ARRAY);
  record(eds, 0x6092, 'Feed constant', [['feed', DataType.UNSIGNED32, 1], ['shaft revolutions', DataType.UNSIGNED32, 1]], ObjectType.ARRAY);
  variable(eds, 0x6098, 'Homing method', DataType.INTEGER8, 37);
  record(eds, 0x6099, 'Homing speeds', [['speed during search for switch', DataType.UNSIGNED32, 5000], ['speed during search for zero', DataType.UNSIGNED32, 1000]], ObjectType.ARRAY);
  variable(eds, 0x609a, 'Homing acceleration', DataType.UNSIGNED32, 100000);
  record(eds, 0x60c2, 'Interpolation time period', [
    ['interpolation time period value', DataType.UNSIGNED8, 2],
    ['interpolation time index', DataType.INTEGER8, -3],
  ]);
  variable(eds, 0x6502, 'Supported drive modes', DataType.UNSIGNED32, SUPPORTED_MODES, CONST);

  // The drive's own PDOs at power-on (CiA 402 predefined), transmission type 1 (every SYNC).
  pdo(eds, 0x1400, 0x200 + node, [mapEntry(0x6040, 0, 16)], 1);
  pdo(eds, 0x1401, 0x300 + node, [mapEntry(0x6040, 0, 16), mapEntry(0x6060, 0, 8)], 1);
  pdo(eds, 0x1800, 0x180 + node, [mapEntry(0x6041, 0, 16)], 1);
  pdo(eds, 0x1801, 0x280 + node, [mapEntry(0x6041, 0, 16), mapEntry(0x6061, 0, 8)], 1);
  pdo(eds, 0x1802, 0x380 + node, [mapEntry(0x6041, 0, 16), mapEntry(0x6064, 0, 32)], 1);
  pdo(eds, 0x1803, 0x480 + node, [mapEntry(0x6041, 0, 16), mapEntry(0x606c, 0, 32)], 1);
  return eds;
}

module.exports = { driveDictionary, mapEntry, DEVICE_TYPE_DRIVE, SUPPORTED_MODES };
