// The tracking game (docs/training-modes.md, "Tablet"): a cursor driven by the ankle's measured
// angle and one target at a time appearing inside the range the session allows; the patient
// moves the foot onto it. A target is hit once the cursor has stayed on it for kDwellS; then the
// next one appears elsewhere (or, given a list of targets, the next of the list: the ends of a
// guided plan). Hits and the time on target are counted from Play on. A guide line (the plan's
// angle now) may be drawn beside. Fed with every telemetry sample of the run (app.js through
// active_live.js).
//
// The score is the samples' own: it runs on their loop time (t_s), never on when they arrive,
// so telemetry that comes in bursts (a busy tablet, Wi-Fi) scores as telemetry that comes
// smoothly. What it does not know it does not count: the time between samples too far apart
// (telemetry dropped), samples of a session not running (paused), and, after the screen got no
// sample for longer than the dead-man's window, the samples that arrive late from that time (the
// patient saw nothing then; a robot that lost the tablet has paused). While no sample arrives
// the game shows that it waits.
import { fit } from "./active_canvas.js";

const kDwellS = 0.15;       // on the target this long: a hit
const kHalfWidthDeg = 2.0;  // a target is 4° wide
const kMarginDeg = 1.0;     // targets stay this far inside the range
const kMaxStepS = 0.2;      // samples further apart (25 Hz: 40 ms) are not joined: the foot between is unknown
const kShowGapS = 0.5;      // no sample arrived for this long: the game shows it waits (a burst's pause is shorter)

/// A small seeded generator (mulberry32): the targets follow from the seed and the samples, so a
/// game can be replayed (the browser tests compare one fed in bursts with one fed smoothly).
function seeded(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = Math.imul(a ^ (a >>> 15), 1 | a);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

export class TrackingGame {
  /// `deadmanS`: the dead-man's window (GET /limits' deadman_s).
  constructor(canvas, { deadmanS = 2 } = {}) {
    this.canvas = canvas;
    this.deadmanS = deadmanS;
    // The clock: the least delay seen from a sample's loop time to its arrival (what maps the
    // tablet's clock onto loop time), the last sample's loop time and arrival.
    Object.assign(this, { minDelayS: Infinity, sampleT: null, arrivalS: null, cursor: null, skipThroughT: -Infinity });
    this.reset({ minDeg: -10, maxDeg: 10 });
  }

  /// A new game over [minDeg, maxDeg] (the signed angles the session can reach); `targets`, when
  /// given, the targets in turn instead of random ones; `seed` those random targets' seed.
  reset({ minDeg, maxDeg, targets = null, seed = Math.floor(Math.random() * 4294967296) }) {
    Object.assign(this, {
      minDeg, maxDeg, targets, seed, random: seeded(seed), targetMin: null, targetMax: null, hits: 0, onTargetS: 0, dwellS: 0,
      lastT: null, target: null, guide: null, playing: false, playFromT: -Infinity, notCountedS: 0,
    });
    this.next();
  }

  /// Play pressed at `nowS` (the tablet's clock, as the arrivals): the game counts the samples
  /// measured from then on, not those of a burst still on its way that were measured before.
  play(nowS) {
    this.playing = true;
    this.playFromT = Number.isFinite(this.minDelayS) ? nowS - this.minDelayS : -Infinity;
  }

  /// Targets only within [minDeg, maxDeg] of the range shown (the side asked now), or anywhere
  /// for null: a target outside moves in.
  setTargetRange(range) {
    const lo = range ? range.minDeg : null, hi = range ? range.maxDeg : null;
    if (lo === this.targetMin && hi === this.targetMax) return;
    Object.assign(this, { targetMin: lo, targetMax: hi });
    if (range && (this.target < lo + kMarginDeg || this.target > hi - kMarginDeg)) this.next();
  }

  /// The next target, away from the last one (at least a third of the range away when it can).
  next() {
    this.dwellS = 0;
    if (this.targets?.length) {
      const i = this.targets.indexOf(this.target);
      this.target = this.targets[(i + 1) % this.targets.length];
      return;
    }
    const min = this.targetMin ?? this.minDeg, max = this.targetMax ?? this.maxDeg;
    const lo = min + kMarginDeg + kHalfWidthDeg, hi = max - kMarginDeg - kHalfWidthDeg;
    if (hi <= lo) { this.target = (min + max) / 2; return; }
    let t;
    for (let i = 0; i < 20; i++) {
      t = lo + this.random() * (hi - lo);
      if (this.target === null || Math.abs(t - this.target) >= (hi - lo) / 3) break;
    }
    this.target = t;
  }

  /// One sample: the measured angle (°) at loop time tS, arrived at arrivalS (the tablet's clock,
  /// seconds); `running`: the session moves (not paused).
  step(angleDeg, tS, { arrivalS = tS, running = true } = {}) {
    if (this.sampleT !== null && tS < this.sampleT) {  // a new time origin (the daemon restarted)
      Object.assign(this, { minDelayS: Infinity, lastT: null, playFromT: -Infinity, skipThroughT: -Infinity });
    }
    if (this.arrivalS !== null && arrivalS - this.arrivalS > this.deadmanS) {
      // Nothing arrived for longer than the dead-man's window: what comes now from that time was
      // never seen by the patient (a step's margin: the delay seen least may be a little long).
      if (this.playing) this.notCountedS += arrivalS - this.arrivalS;
      this.skipThroughT = arrivalS - this.minDelayS + kMaxStepS;
    }
    this.minDelayS = Math.min(this.minDelayS, arrivalS - tS);
    Object.assign(this, { sampleT: tS, arrivalS, cursor: angleDeg });
    if (!this.playing || !running || tS < this.playFromT || tS <= this.skipThroughT) {
      this.lastT = null;  // not joined to the next counted sample
      this.dwellS = 0;
      return;
    }
    let dt = this.lastT === null ? 0 : tS - this.lastT;
    this.lastT = tS;
    if (dt > kMaxStepS) {
      this.notCountedS += dt;
      dt = 0;
      this.dwellS = 0;
    }
    if (Math.abs(angleDeg - this.target) <= kHalfWidthDeg) {
      this.onTargetS += dt;
      this.dwellS += dt;
      if (this.dwellS >= kDwellS) {
        this.hits += 1;
        this.next();
      }
    } else {
      this.dwellS = 0;
    }
  }

  /// How long no sample has arrived at `nowS` when that is long enough to show (else 0).
  waitingS(nowS) {
    const silent = this.arrivalS === null ? 0 : nowS - this.arrivalS;
    return silent > kShowGapS ? silent : 0;
  }

  /// The game; `waiting` while no sample arrives (waitingS): the cursor hollow and grey where it
  /// was last seen, and the game says it waits.
  draw(leftLabel, rightLabel, waiting = false) {
    const { g, w, h } = fit(this.canvas);
    const x = (v) => 24 + ((v - this.minDeg) / (this.maxDeg - this.minDeg || 1)) * (w - 48);
    g.fillStyle = "#eef0f2";
    g.fillRect(24, h / 2 - 30, w - 48, 60);
    g.fillStyle = this.playing && !waiting ? "rgba(23,115,58,0.45)" : "rgba(154,160,166,0.45)";
    g.fillRect(x(this.target - kHalfWidthDeg), h / 2 - 40, x(this.target + kHalfWidthDeg) - x(this.target - kHalfWidthDeg), 80);
    if (Number.isFinite(this.guide) && !waiting) {
      g.strokeStyle = "#0b5cad";
      g.lineWidth = 3;
      g.setLineDash([8, 6]);
      g.beginPath();
      g.moveTo(x(Math.max(this.minDeg, Math.min(this.maxDeg, this.guide))), h / 2 - 46);
      g.lineTo(x(Math.max(this.minDeg, Math.min(this.maxDeg, this.guide))), h / 2 + 46);
      g.stroke();
      g.setLineDash([]);
      g.lineWidth = 1;
    }
    g.fillStyle = "#1b1b1b";
    g.textAlign = "left";
    g.fillText(leftLabel, 24, 20);
    g.textAlign = "right";
    g.fillText(rightLabel, w - 24, 20);
    if (this.cursor !== null) {
      const cx = x(Math.max(this.minDeg, Math.min(this.maxDeg, this.cursor)));
      g.beginPath();
      g.arc(cx, h / 2, 18, 0, 2 * Math.PI);
      if (waiting) {
        g.strokeStyle = "#7a7a7a";
        g.lineWidth = 4;
        g.stroke();
        g.lineWidth = 1;
      } else {
        g.fillStyle = "#b3001b";
        g.fill();
      }
    }
    if (waiting) {
      g.fillStyle = "#1b1b1b";
      g.textAlign = "center";
      g.font = "bold 22px system-ui, sans-serif";
      g.fillText("Waiting for the robot…", w / 2, h - 8);
    }
  }
}
