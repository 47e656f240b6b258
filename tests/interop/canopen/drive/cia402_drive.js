// A CiA 402 drive on node-canopen, written from CiA 301/402: node-canopen's Device serves the
// object dictionary (SDO server, NMT, heartbeat producer and consumer, PDOs, SYNC, EMCY), and
// this application adds what the profile asks of a drive: the power state machine (controlword
// by SDO at once in every NMT state in which SDO works, by RPDO on SYNC), cyclic synchronous
// position (the target taken on each SYNC, position and velocity actual, statusword bit 12),
// homing on the current position (mode 6, method 37), the quick stop ramp, the reaction to a
// lost heartbeat (0x6007, 0x605A, 0x1029, EMCY 0x8130, 0x1001, 0x1003), the boot-up message, the
// power-on values back on NMT reset, and a load cell (0x2100) that sees the leg's position.
'use strict';

const { Device, NmtState } = require('canopen');
const rules = require('./sdo_rules');

const STATE = {
  switch_on_disabled: 0x0040, ready_to_switch_on: 0x0021, switched_on: 0x0023,
  operation_enabled: 0x0027, quick_stop_active: 0x0007, fault_reaction_active: 0x000f, fault: 0x0008,
};
const VOLTAGE_ENABLED = 0x0010;
const REMOTE = 0x0200;
const TARGET_REACHED = 0x0400;
const MODE_SPECIFIC = 0x1000; // CSP: drive follows the command value; homing: attained
const MAX_SPEED_UM_S = 200000;
const RAMP_TICK_MS = 2;
const LOSS_EMCY = 0x8130;
// The load cell: a spring of 2 N/mm on the leg around 40 N, in 0.1 N.
const FORCE_AT_HOME_DN = 400;
const FORCE_DN_PER_UM = 0.02;

class Cia402Drive {
  /**
   * @param {object} a
   * @param {number} a.node - node id
   * @param {Eds} a.eds - the dictionary (dictionary.js, as the variant left it)
   * @param {object} a.variant - variants.js: modes, ignoresMode, uploadOverride, outgoing
   * @param {Function} a.send - sends one frame {id, data} on the bus
   * @param {Function} [a.say] - prints one line about the drive
   * @param {number} [a.positionUm] - where the leg is at power-on
   */
  constructor({ node, eds, variant, send, say = () => {}, positionUm = 0 }) {
    this.node = node;
    this.eds = eds;
    this.variant = variant;
    this.say = (text) => say(`node ${node}: ${text}`);
    this.device = new Device({ id: node, eds, enableLss: false });
    this.device.on('message', (m) => {
      const out = variant.outgoing ? variant.outgoing(m, this) : m;
      if (out) send(out);
    });
    this.sendRaw = send;
    this.powerOn = this._snapshot();
    this.position = positionUm;
    this.velocity = 0;
    this.state = 'switch_on_disabled';
    this.previousControlword = 0;
    this.homed = false;
    this.lossActive = false;
    this.rampTimer = null;
    this.afterRamp = null;
    this.lastSync = 0;
    this._hook(0x6040, () => this._controlword(this._value(0x6040)));
    this._hook(0x6060, () => this._mode(this._value(0x6060)));
    this._hook(0x1003, (obj) => { if (obj.subIndex === 0 && obj.value === 0) this._clearHistory(); });
    this._publish();
  }

  start() {
    const nmt = this.device.nmt;
    let previous = NmtState.INITIALIZING;
    nmt.on('changeState', (state) => {
      // Boot-up (CiA 301): the first message after initialisation, a heartbeat saying 0x00.
      if (previous === NmtState.INITIALIZING && state === NmtState.PRE_OPERATIONAL) this.sendRaw({ id: 0x700 + this.node, data: Buffer.from([0]) });
      if (state === NmtState.OPERATIONAL) this._reportPdos();
      if (state !== previous) this.say(`NMT ${Object.keys(NmtState).find((k) => NmtState[k] === state)}`);
      previous = state;
    });
    nmt.on('reset', (resetNode) => this._reset(resetNode));
    nmt.on('timeout', (id) => this._masterLost(id));
    nmt.on('heartbeat', ({ deviceId }) => this._heardAgain(deviceId));
    this.device.sync.on('sync', () => this._cycle());
    this.device.start();
  }

  stop() {
    clearInterval(this.rampTimer);
    this.device.stop();
  }

  /** A frame from the bus: SDO requests pass the profile's checks first. */
  receive(frame) {
    this.noteNmt(frame);
    if (frame.id === 0x600 + this.node && this.device.state !== NmtState.STOPPED && this.device.state !== NmtState.INITIALIZING) {
      const request = rules.parseRequest(frame.data);
      if (request && request.kind === 'download') {
        const code = rules.downloadAbort(this.eds, request.index, request.sub, request.raw, request.sizeIndicated, this.variant.modes);
        if (code) {
          this.sendRaw(rules.abortFrame(this.node, request.index, request.sub, code));
          return;
        }
      }
      if (request && request.kind === 'upload' && this.variant.uploadOverride) {
        const raw = this.variant.uploadOverride(request.index, request.sub, this.eds);
        if (raw) {
          this.sendRaw(rules.uploadFrame(this.node, request.index, request.sub, raw));
          return;
        }
      }
    }
    this.device.receive(frame);
  }

  // ---- the power state machine (CiA 402 §6) -------------------------------------------------

  _controlword(cw) {
    const faultReset = (cw & 0x80) !== 0 && (this.previousControlword & 0x80) === 0;
    const homingStart = (cw & 0x10) !== 0 && (this.previousControlword & 0x10) === 0;
    this.previousControlword = cw;
    const s = this.state;
    if (s === 'fault') {
      if (faultReset) {
        this.eds.getEntry(0x603f).value = 0;
        this.eds.getEntry(0x1001).value = 0;
        this._enter('switch_on_disabled');
      }
      return;
    }
    if (s === 'fault_reaction_active') return;
    const disableVoltage = (cw & 0x02) === 0;
    const quickStop = (cw & 0x06) === 0x02;
    const shutdown = (cw & 0x87) === 0x06;
    const switchOn = (cw & 0x8f) === 0x07;
    const enable = (cw & 0x8f) === 0x0f;
    if (s === 'quick_stop_active') {
      if (disableVoltage) this._enter('switch_on_disabled');
      else if (enable && this._value(0x605a) >= 5) this._enter('operation_enabled');
      return;
    }
    if (disableVoltage || (quickStop && s !== 'operation_enabled')) {
      if (s !== 'switch_on_disabled') this._enter('switch_on_disabled');
    } else if (quickStop) {
      this._quickStop(() => (this._value(0x605a) >= 5 ? null : 'switch_on_disabled'));
    } else if (shutdown) {
      if (s !== 'ready_to_switch_on') this._enter('ready_to_switch_on');
    } else if (switchOn) {
      if (s === 'ready_to_switch_on' || s === 'operation_enabled') this._enter('switched_on');
    } else if (enable) {
      if (s === 'switched_on' || s === 'ready_to_switch_on') this._enter('operation_enabled');
      else if (s === 'operation_enabled' && homingStart && this._value(0x6061) === 6) this._home();
    }
  }

  _enter(state) {
    if (state === 'operation_enabled') {
      // Enabling never makes the drive jump: its target is where it is.
      this.eds.getEntry(0x607a).value = this.position;
      this.homed = false;
    }
    if (state !== 'quick_stop_active' && state !== 'fault_reaction_active') this._stopRamp();
    if (state !== 'operation_enabled') this.velocity = state === 'quick_stop_active' || state === 'fault_reaction_active' ? this.velocity : 0;
    this.state = state;
    this.say(`power state ${state}`);
    this._publish();
  }

  /** Down the quick stop ramp (0x6085); then the state `next()` names (null: stay). */
  _quickStop(next, state = 'quick_stop_active') {
    this._enter(state);
    this.afterRamp = next;
    const option = this._value(0x605a);
    if (option === 0 && state === 'quick_stop_active') {
      this.velocity = 0;
      this._enter('switch_on_disabled');
      return;
    }
    this._stopRamp();
    this.rampTimer = setInterval(() => this._rampTick(), RAMP_TICK_MS);
  }

  _rampTick() {
    const dt = RAMP_TICK_MS / 1000;
    const decel = Math.max(1, this._value(0x6085));
    const v = this.velocity;
    const dv = decel * dt;
    this.velocity = Math.abs(v) <= dv ? 0 : v - Math.sign(v) * dv;
    this.position = Math.round(this.position + ((v + this.velocity) / 2) * dt);
    if (this.velocity === 0) {
      this._stopRamp();
      const next = this.afterRamp ? this.afterRamp() : null;
      if (next) this._enter(next);
    }
    this._publish();
  }

  _stopRamp() {
    clearInterval(this.rampTimer);
    this.rampTimer = null;
  }

  _mode(mode) {
    if (this.variant.ignoresMode) return; // accepted, never taken: 0x6061 keeps its value
    this.eds.getEntry(0x6061).value = mode;
    this._publish();
  }

  /** Homing method 37: the current position is the home position (0x607C). */
  _home() {
    this.position = this._value(0x607c);
    this.eds.getEntry(0x607a).value = this.position;
    this.homed = true;
    this._publish();
  }

  // ---- cyclic synchronous position ----------------------------------------------------------

  /** The cycle time the master states: 0x1006, else 0x60C2, else the SYNC interval seen. */
  _cycleSeconds(now) {
    const period = this._value(0x1006);
    if (period > 0) return period * 1e-6;
    const ip = this.eds.getEntry(0x60c2);
    if (ip && ip[1].value > 0) return ip[1].value * 10 ** ip[2].value;
    return this.lastSync ? Math.min(0.1, (now - this.lastSync) / 1000) : 0.002;
  }

  _cycle() {
    const now = Date.now();
    const dt = this._cycleSeconds(now);
    this.lastSync = now;
    if (this.device.state !== NmtState.OPERATIONAL) return; // PDOs, and so their commands, do not apply
    this._controlword(this._value(0x6040));
    if (this.state === 'operation_enabled' && this._value(0x6061) === 8) {
      const target = this._value(0x607a);
      const limit = MAX_SPEED_UM_S * dt;
      const step = Math.max(-limit, Math.min(limit, target - this.position));
      this.position += step;
      this.velocity = Math.round(step / dt);
    } else if (!this.rampTimer) {
      this.velocity = 0;
    }
    this._publish();
  }

  /** The objects TPDOs carry, from the drive's state. */
  _publish() {
    const e = this.eds;
    let sw = STATE[this.state] | REMOTE;
    if (this.state !== 'switch_on_disabled' && this.state !== 'fault') sw |= VOLTAGE_ENABLED;
    const mode = this._value(0x6061);
    if (this.state === 'operation_enabled' && mode === 8) {
      sw |= MODE_SPECIFIC;
      if (Math.abs(this._value(0x607a) - this.position) < 10) sw |= TARGET_REACHED;
    }
    if (this.state === 'operation_enabled' && mode === 6 && this.homed) sw |= MODE_SPECIFIC | TARGET_REACHED;
    e.getEntry(0x6041).value = sw;
    e.getEntry(0x6064).value = this.position;
    e.getEntry(0x606c).value = this.velocity;
    e.getEntry(0x2100).value = Math.round(FORCE_AT_HOME_DN + FORCE_DN_PER_UM * this.position);
  }

  // ---- the master's heartbeat lost (CiA 301 0x1016/0x1029, CiA 402 0x6007) -----------------

  _masterLost(deviceId) {
    const option = this._value(0x6007);
    this.say(`heartbeat of node ${deviceId} lost (0x6007 = ${option})`);
    this.lossActive = true;
    const active = ['ready_to_switch_on', 'switched_on', 'operation_enabled'].includes(this.state);
    if (option === 1) {
      this.eds.getEntry(0x603f).value = LOSS_EMCY;
      this._quickStop(() => 'fault', 'fault_reaction_active');
    } else if ((option === 2 || option === 3 || option < 0) && active) {
      if (option === 3 || option < 0) {
        if (this.state === 'operation_enabled') this._quickStop(() => (this._value(0x605a) >= 5 ? null : 'switch_on_disabled'));
        else this._enter('switch_on_disabled');
      } else {
        this._enter('switch_on_disabled');
      }
    }
    this.eds.getEntry(0x1001).value = this._value(0x1001) | 0x11;
    this._pushHistory(LOSS_EMCY);
    const info = Buffer.alloc(5);
    info.writeUInt16LE(this._value(0x6041), 0);
    this.device.emcy.write(LOSS_EMCY, info);
    const behaviour = this.eds.getEntry(0x1029)[1].value;
    if (behaviour === 0 && this.device.state === NmtState.OPERATIONAL) this.device.nmt.setState(NmtState.PRE_OPERATIONAL);
    if (behaviour === 2) this.device.nmt.setState(NmtState.STOPPED);
  }

  _heardAgain(deviceId) {
    if (!this.lossActive) return;
    this.lossActive = false;
    this.say(`heartbeat of node ${deviceId} heard again`);
    this.eds.getEntry(0x1001).value = this.state === 'fault' ? 0x01 : 0;
    this.device.emcy.write(0x0000);
  }

  _pushHistory(code) {
    const history = this.eds.getEntry(0x1003);
    for (let i = 8; i > 1; --i) history[i].raw = Buffer.from(history[i - 1].raw);
    history[1].value = code;
    history.at(0).raw = Buffer.from([Math.min(8, history.at(0).value + 1)]);
  }

  _clearHistory() {
    const history = this.eds.getEntry(0x1003);
    for (let i = 1; i <= 8; ++i) history[i].value = 0;
  }

  // ---- resets ----------------------------------------------------------------------------

  /** Every value of the dictionary, as raw bytes, keyed by index and sub-index. */
  _snapshot() {
    const image = [];
    for (const entry of this.eds.values()) {
      if (entry.index < 0x1000) continue; // the data type definitions
      if (entry.subNumber > 0) {
        for (let i = 0; i < 256; ++i) if (entry.at(i)) image.push([entry.index, i, Buffer.from(entry.at(i).raw)]);
      } else {
        image.push([entry.index, null, Buffer.from(entry.raw)]);
      }
    }
    return image;
  }

  /** NMT reset communication: 0x1000..0x1FFF to power-on values; reset node: everything. */
  _reset(resetNode) {
    const application = resetNode === true && this._resetKind !== 'communication';
    for (const [index, sub, raw] of this.powerOn) {
      if (!application && (index < 0x1000 || index > 0x1fff)) continue;
      const entry = this.eds.getEntry(index);
      if (!entry) continue;
      const target = sub === null ? entry : entry.at(sub);
      if (target) target.raw = Buffer.from(raw);
    }
    this.lossActive = false;
    if (application) {
      this._stopRamp();
      this.state = 'switch_on_disabled';
      this.velocity = 0;
      this.previousControlword = 0;
    }
    // node-canopen's own reset (Eds.reset: top-level values to their defaults) runs beside this
    // one; the objects that show the drive's state are published again after it.
    setImmediate(() => this._publish());
  }

  /** Called by the NMT command path before node-canopen handles it, to tell the two resets apart. */
  noteNmt(frame) {
    if (frame.id === 0 && frame.data.length >= 2 && (frame.data[1] === 0 || frame.data[1] === this.node))
      this._resetKind = frame.data[0] === 0x82 ? 'communication' : frame.data[0] === 0x81 ? 'node' : this._resetKind;
  }

  _reportPdos() {
    const parts = [];
    for (const base of [0x1400, 0x1800]) {
      for (let n = 0; n < 4; ++n) {
        const comm = this.eds.getEntry(base + n);
        if (!comm) continue;
        const cob = comm[1].value >>> 0;
        parts.push(`${(base + n).toString(16)}=${cob & 0x80000000 ? 'off' : '0x' + (cob & 0x7ff).toString(16)}`);
      }
    }
    this.say(`PDOs at NMT start: ${parts.join(' ')}`);
  }

  _value(index) {
    return this.eds.getEntry(index).value;
  }

  _hook(index, fn) {
    const entry = this.eds.getEntry(index);
    if (entry) entry.on('update', fn);
  }
}

module.exports = { Cia402Drive, STATE };
