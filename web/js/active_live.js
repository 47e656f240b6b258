// An active session on the Run tab (docs/training-modes.md): what the patient is asked now in
// large words, the patient's torque as a large number, and per mode a screen the patient can
// follow: hold and push, a torque gauge with the target band on the side to push; constant
// speed, the torque–angle curve of each stroke drawn as it goes; and the tracking game, its
// cursor driven by the ankle's angle; the modes in which the patient moves the foot have their
// panel in active_modes_live.js. Once the session has ended, its results (active_results.js).
// Fed by app.js: adoptActive(), activeTelemetry(), activeEvent().
import { $, state } from "./ui.js";
import { DIRECTIONS, num } from "./words.js";
import { isActiveKind, isAdmittanceKind, phaseWords } from "./active_words.js";
import { drawCurves, drawGauge } from "./active_canvas.js";
import { TrackingGame } from "./active_game.js";
import { targetBand } from "./active_setup.js";
import { renderActiveResult } from "./active_results.js";
import { shareMeasurable } from "./active_share.js";
import { atRangeEnd, drawModePanel, gameRange, modeTelemetry, reachedProbe, resetModeLive } from "./active_modes_live.js";

// The tablet's clock for the game's arrivals (seconds): the telemetry's own time is loop time.
const nowS = () => performance.now() / 1000;
const ENDED = new Set(["completed", "stopped", "aborted", "interrupted"]);
/// How long the game has waited for the run's telemetry, shown (0: none missing or not running).
const waitingS = (run) => (game && run && ["running", "paused"].includes(run.state) ? game.waitingS(nowS()) : 0);
let game = null, dirty = false, last = null;
const strokes = [];  // the isokinetic strokes so far: {key, points: [[angle, torque]...]}

const isActive = (run) => run && isActiveKind(run.kind);
const axisOf = (motion) => ({ plantarflexion_dorsiflexion: 0, inversion_eversion: 1, adduction_abduction: 2 })[motion] ?? 0;

/// `s` (a stored session) became the Run tab's `run`.
let adoptedId = null;
export function adoptActive(run, s) {
  if (!isActive(run)) return;
  run.active = s.active;
  run.motion = s.active?.motion || run.motion;
  run.activeResults = s.active_results || [];
  run.activeSummary = s.active_summary;
  if (run.shareMeasurable === undefined) {
    shareMeasurable(s).then((known) => {
      run.shareMeasurable = known;
      dirty = true;
    });
  }
  if (adoptedId === run.id && game) return;  // the same session found again: keep its screen
  adoptedId = run.id;
  strokes.length = 0;
  last = null;
  resetModeLive();
  if (!game) {
    game = new TrackingGame($("#game-canvas"));
    $("#game-toggle").addEventListener("click", () => {
      game.reset(gameRange(state.run));
      game.play(nowS());
      dirty = true;
    });
  }
  game.reset(gameRange(run));
  dirty = true;
}

export function activeTelemetry(t, run, ofRun) {
  if (!ofRun || !isActive(run)) return;
  const angle = t.measured_pose_deg[axisOf(run.motion)];
  last = { ...t.active, angle };
  if (isAdmittanceKind(run.kind)) modeTelemetry(run, t.active, angle, game);
  game.deadmanS = state.limits?.deadman_s ?? 2;
  game.step(angle, t.t_s, { arrivalS: nowS(), running: t.state === "running" });
  if (t.active && t.active.phase === "stroke") {
    const key = `${t.active.index}:${Math.sign(t.planned_rate_deg_s[axisOf(run.motion)]) || "0"}`;
    let s = strokes[strokes.length - 1];
    if (!s || (s.key !== key && !key.endsWith(":0"))) strokes.push(s = { key, points: [] });
    s.points.push([angle, (t.active.push_sign || 1) * t.active.patient_torque_nm]);
  }
  dirty = true;
}

/// A session event of the run: a result as it ends, the session's end with its summary.
export function activeEvent(run, e) {
  if (!isActive(run)) return;
  if (e.event === "active_result") run.activeResults = [...(run.activeResults || []), e.result];
  if (e.event === "active") run.activeSummary = e.summary;
}

// While no telemetry arrives the game's waiting is redrawn (its seconds count on).
setInterval(() => { if ((dirty || waitingS(state.run)) && state.run) { dirty = false; draw(state.run); } }, 50);

function draw(run) {
  if (!isActive(run) || $("#active-live").hidden) return;
  const [pos, neg] = DIRECTIONS[run.motion];
  const a = run.active || {};
  const end = atRangeEnd(run, last);  // pushing on at an end: the way the foot can still go
  $("#active-phase").textContent = ENDED.has(run.state) ? "Finished" : run.state === "paused" ? "Paused: relax"
    : end ? `End of the range: now push towards ${end > 0 ? neg : pos}` : last ? phaseWords(run.motion, last, a.mode) : "Waiting for Start";
  const torque = last?.patient_torque_nm;
  $("#active-torque").textContent = !last ? "—" : Math.abs(torque) < 0.05 ? "0 N·m" : `${num(Math.abs(torque))} N·m ${torque > 0 ? pos : neg}`;
  if (a.mode === "isometric") {
    const band = targetBand();
    const max = Math.max(10, band.high * 1.5, Math.abs(last?.patient_torque_nm ?? 0));
    drawGauge($("#active-gauge"), { torque: last?.patient_torque_nm ?? 0, sign: last?.push_sign ?? 0, low: band.low, high: band.high,
      max, leftLabel: `← ${neg}`, rightLabel: `${pos} →` });
    $("#active-band").textContent = `Target: ${num(band.low)}–${num(band.high)} N·m`;
  } else if (a.mode === "isokinetic") {
    const ys = strokes.flatMap((s) => s.points.map(([, y]) => y));
    drawCurves($("#active-curve"), strokes, {
      xRange: [-(a.negative_deg ?? 10) - 1, (a.positive_deg ?? 10) + 1], yRange: [Math.min(-5, ...ys), Math.max(10, ...ys)],
      xLabel: `← ${neg} · angle (°) · ${pos} →`, yLabel: "torque (N·m)",
    });
  } else {
    drawModePanel(run, last);
  }
  const waiting = waitingS(run);
  game.draw(`← ${neg}`, `${pos} →`, waiting > 0);
  $("#game-hits").textContent = String(game.hits);
  $("#game-time").textContent = `${num(game.onTargetS)} s`;
  $("#game-wait").hidden = !waiting;
  $("#game-wait").textContent = waiting ? `No readings from the robot for ${num(waiting)} s: the game waits${
    waiting > game.deadmanS ? " and will not count this time" : ""}` : "";
  $("#game-note").hidden = !(game.playing && game.notCountedS >= 0.05);
  $("#game-note").textContent = `Not counted: ${num(game.notCountedS)} s without readings from the robot`;
  $("#game-toggle").textContent = game.playing ? "Restart the game" : "Play the tracking game";
}

/// Shows the active parts of the Run tab for an active run (and hides them otherwise).
export function renderActiveRun(run) {
  const active = isActive(run);
  $("#active-live").hidden = !active || ENDED.has(run?.state);
  $("#active-gauge-box").hidden = !active || run.active?.mode !== "isometric";
  $("#active-curve-box").hidden = !active || run.active?.mode !== "isokinetic";
  $("#active-mode-box").hidden = !active || !isAdmittanceKind(run.active?.mode);
  // The foot is held still in hold and push: the game needs a foot that moves.
  $("#game-box").hidden = !active || run.active?.mode === "isometric";
  const result = $("#run-active-result");
  result.hidden = !active || !ENDED.has(run.state);
  if (!result.hidden && result.dataset.session !== `${run.id}:${run.state}`) {
    result.dataset.session = `${run.id}:${run.state}`;
    result.replaceChildren();  // not the session before's results while this one's load
    renderActiveResult(result, run.id).catch(() => { result.dataset.session = ""; });
  }
  dirty = true;
}

/// For the browser tests (window.ankleUi).
export const activeProbe = {
  game: () => (game ? { hits: game.hits, onTargetS: game.onTargetS, target: game.target, cursor: game.cursor, playing: game.playing, guide: game.guide,
    seed: game.seed, playFromT: game.playFromT, notCountedS: game.notCountedS, waitingS: waitingS(state.run), minDeg: game.minDeg,
    maxDeg: game.maxDeg } : null),
  strokesDrawn: () => strokes.length,
  activePhase: () => last?.phase ?? null,
  activeLast: () => last,
  activeReached: reachedProbe,
};

const directionCount = (a) => (a.directions === "both" ? 2 : 1);
/// What a program counts and how many it plans: [planned, "pushes"].
function planned(a) {
  switch (a.mode) {
    case "isometric": return [a.contractions_per_direction * directionCount(a), "pushes"];
    case "assist_as_needed": return [a.plan?.cycles ?? 1, "repetitions"];
    case "active_rom": return [directionCount(a), "directions"];
    default: return [2 * (a.repetitions ?? 1), "strokes"];  // isokinetic, isotonic
  }
}

/// The progress line: contractions, strokes, repetitions or directions done of those planned.
export function activeProgress(run, ended) {
  const [count, what] = planned(run.active || {});
  const done = (run.activeResults || []).length;
  if (run.state === "created") return { text: `${count} ${what} planned`, share: 0 };
  return { text: `${done} of ${count} ${what} done${ended ? "" : run.state === "paused" ? " (paused)" : ""}`, share: count ? done / count : 0 };
}
