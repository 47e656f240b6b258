// Unit test of web/js/active_game.js under node (ctest web.csv): the tracking game's score is the
// samples' own, whatever the way they arrive. Telemetry that comes in bursts (nothing for 300 ms,
// then the lot) or with jitter scores as telemetry that comes smoothly; Play counts from the loop
// time it was pressed at, not from a burst still on its way; what the game cannot know is not
// counted: the time across dropped samples, a paused session, and the samples that arrive late
// after the screen got nothing for longer than the dead-man's window. The browser side (what the
// patient and the therapist see during a gap) is in tests/web/active_test.mjs.
import assert from "node:assert/strict";
import { test } from "node:test";

import { TrackingGame } from "../../web/js/active_game.js";

const RATE_MS = 40;  // the tablet's 25 Hz telemetry
const T0_MS = 100000;  // loop time of the first sample
/// The foot sweeping ±8° at 10 °/s (a constant-speed session): the angle at loop time tMs.
function sweepDeg(tMs) {
  const phase = ((tMs - T0_MS) / 1000) % 3.2;
  return phase < 1.6 ? -8 + 10 * phase : 8 - 10 * (phase - 1.6);
}
/// Samples {tMs, angle} over `seconds`, each arriving at arrive(tMs) (ms, the tablet's clock).
function samples(seconds, arrive, angle = sweepDeg) {
  const out = [];
  for (let t = T0_MS; t < T0_MS + seconds * 1000; t += RATE_MS) out.push({ tMs: t, angle: angle(t), atMs: arrive(t) });
  return out.sort((a, b) => a.atMs - b.atMs || a.tMs - b.tMs);  // in the order they arrive
}
/// A game of seed 7 over ±8°, played from the loop time `playAtMs` pressed on the tablet's clock.
function play(feed, { playAtMs = T0_MS + 20, targets = null, running = () => true } = {}) {
  const game = new TrackingGame(null, { deadmanS: 2 });
  game.reset({ minDeg: -8, maxDeg: 8, targets, seed: 7 });
  let played = false;
  for (const s of feed) {
    if (!played && s.atMs >= playAtMs) {
      game.play(playAtMs / 1000);
      played = true;
    }
    game.step(s.angle, s.tMs / 1000, { arrivalS: s.atMs / 1000, running: running(s.tMs) });
  }
  return game;
}
const score = (g) => ({ hits: g.hits, onTargetS: Number(g.onTargetS.toFixed(9)), target: g.target });

const smooth = (t) => t + 20;
const bursts = (t) => Math.ceil((t + 20) / 300) * 300;  // held, then released every 300 ms

test("bursts and jitter score as smooth telemetry", () => {
  const reference = score(play(samples(30, smooth), { playAtMs: T0_MS + 1000 }));
  assert.ok(reference.hits >= 5, `the sweep crosses targets: ${JSON.stringify(reference)}`);
  assert.deepEqual(score(play(samples(30, bursts), { playAtMs: T0_MS + 1000 })), reference);
  // 0–450 ms late, each sample after the one before (one WebSocket keeps their order).
  let jitter = 0, previous = 0;
  const jittery = (t) => (previous = Math.max(previous, t + 20 + (jitter = (jitter * 7919 + 104729) % 450)));
  assert.deepEqual(score(play(samples(30, jittery), { playAtMs: T0_MS + 1000 })), reference);
});

test("Play counts from the loop time it was pressed at, not from a burst still on its way", () => {
  // Pressed 10 ms before a burst's release: the burst's samples were measured before the press.
  const pressMs = T0_MS + 2390;
  const reference = score(play(samples(10, smooth), { playAtMs: pressMs }));
  assert.deepEqual(score(play(samples(10, bursts), { playAtMs: pressMs })), reference);
});

test("a gap beyond the dead-man's window counts neither hits nor time, and is said", () => {
  // Nothing arrives from 110 s to 113 s, then the samples of those 3 s all at once.
  const late = (t) => (t >= 110000 && t < 113000 ? 113020 : t + 20);
  const game = play(samples(30, late));
  // The same game without the samples of the gap (and of a step after it, the game's margin).
  const without = play(samples(30, smooth).filter((s) => s.tMs < 110000 || s.tMs > 113200));
  assert.deepEqual(score(game), score(without));
  assert.ok(Math.abs(game.notCountedS - 3.04) < 1e-6, `time not counted: ${game.notCountedS}`);
  // Counting the late samples would have scored the gap: the check can fail.
  assert.notDeepEqual(score(game), score(play(samples(30, smooth))));
});

test("the time across dropped samples is not on target; a paused session counts nothing", () => {
  const onTarget = () => 0;  // the foot held on the one target, at 0°
  const dropped = samples(2, smooth, onTarget).filter((s) => s.tMs - T0_MS < 800 || s.tMs - T0_MS >= 1800);
  const game = play(dropped, { targets: [0], playAtMs: T0_MS });
  assert.ok(Math.abs(game.onTargetS - (0.76 + 0.16)) < 1e-9, `on target: ${game.onTargetS}`);
  assert.ok(Math.abs(game.notCountedS - 1.04) < 1e-9, `not counted: ${game.notCountedS}`);
  const paused = play(samples(2, smooth, onTarget), { targets: [0], playAtMs: T0_MS, running: (t) => t - T0_MS < 400 || t - T0_MS >= 1000 });
  assert.ok(Math.abs(paused.onTargetS - (0.36 + 0.96)) < 1e-9, `on target: ${paused.onTargetS}`);
  assert.equal(paused.notCountedS, 0);
});

test("the game shows it waits once no sample has come for half a second, not in a burst's pause", () => {
  const game = play(samples(1, smooth));
  const lastS = game.arrivalS;
  assert.equal(game.waitingS(lastS + 0.3), 0);
  assert.ok(Math.abs(game.waitingS(lastS + 1.5) - 1.5) < 1e-9);
});
