// The live screens of the modes in which the patient moves the foot (docs/training-modes.md), on
// the Run tab beside the tracking game: push against resistance, a gauge of the patient's push
// whose grey middle (the resistance either way) holds the foot still; guided with help as
// needed, the plan's angle now (also the game's blue line), how much the robot helps now and the
// patient's share of the work per repetition as each ends; active range, per direction the
// furthest reached so far beside the passive range. And where the game's targets lie in each
// mode. Fed by active_live.js.
import { $, state } from "./ui.js";
import { DIRECTIONS, angleWords, cap, num } from "./words.js";
import { pushWords } from "./active_words.js";
import { drawRangeBars, drawResistance } from "./active_canvas.js";
import { SHARE_NOT_MEASURABLE } from "./active_share.js";

const reached = { pos: 0, neg: 0 };  // active range: the furthest so far each way, while asked (°)

/// A new run: nothing reached yet.
export function resetModeLive() {
  reached.pos = 0;
  reached.neg = 0;
}

/// The furthest the patient may go each way: the patient's limits less the planning margin.
function reachable(run) {
  const [pos, neg] = DIRECTIONS[run.motion];
  const rom = run.patient?.rom_limits_deg || {};
  const margin = state.limits?.plan_margin_deg ?? 0.5;
  return { pos: Math.max(0, (rom[pos] ?? 10) - margin), neg: Math.max(0, (rom[neg] ?? 10) - margin) };
}

/// Where the game's targets lie: {minDeg, maxDeg} and, for a guided plan, its two ends in turn.
export function gameRange(run) {
  const a = run.active || {};
  if (a.mode === "isokinetic" || a.mode === "isotonic") return { minDeg: -a.negative_deg, maxDeg: a.positive_deg };
  const r = reachable(run);
  if (a.mode === "assist_as_needed") {
    const p = a.plan || {}, up = p.amplitude_deg ?? 5, down = p.amplitude_neg_deg ?? up;
    // The plan's ends, a degree short (the target is 4° wide: the plan crosses it).
    const end = (deg) => (deg > 2 ? deg - 1 : deg / 2);
    return { minDeg: -Math.min(r.neg, down + 2), maxDeg: Math.min(r.pos, up + 2), targets: [end(up), -end(down)] };
  }
  if (a.mode === "active_rom") {
    // Walls a degree inside (docs/training-modes.md): the targets stay where the foot can go.
    return { minDeg: -Math.max(0, r.neg - 1), maxDeg: Math.max(0, r.pos - 1) };
  }
  return { minDeg: -r.neg, maxDeg: r.pos };
}

/// One telemetry sample of an admittance mode: the game's targets on the side asked (active range),
/// the plan's angle is its guide line (guided), and the furthest reached is kept.
export function modeTelemetry(run, act, angle, game) {
  const mode = run.active?.mode;
  if (act?.phase !== "interactive" || !Number.isFinite(angle)) {
    game.guide = null;
    return;
  }
  if (mode === "assist_as_needed") game.guide = act.target;
  if (mode === "active_rom") {
    // Only the way asked counts, as in the result (a foot swinging back is not a reach that way).
    if (act.push_sign > 0 && angle > reached.pos) reached.pos = angle;
    if (act.push_sign < 0 && -angle > reached.neg) reached.neg = -angle;
    // The targets on the side asked now, the whole range still shown.
    if (act.push_sign) game.setTargetRange(act.push_sign > 0 ? { minDeg: 0, maxDeg: game.maxDeg } : { minDeg: game.minDeg, maxDeg: 0 });
  }
}

/// Push against resistance: the patient pushes beyond the resistance against an end of the range
/// (the push beats the resistance but the foot stays there): the sign of that end, else 0.
export function atRangeEnd(run, last) {
  const torque = last?.patient_torque_nm ?? 0;
  if (run.active?.mode !== "isotonic" || !last || Math.abs(torque) <= (run.active.resist_nm ?? 0)) return 0;
  const end = torque > 0 ? run.active.positive_deg : -run.active.negative_deg;
  return Math.abs(last.angle - end) < 0.5 ? Math.sign(torque) : 0;
}

function line(testid, text, cls = "big-line") {
  const p = document.createElement("p");
  p.className = cls;
  p.dataset.testid = testid;
  p.textContent = text;
  return p;
}

/// The panel of the run's mode; `last` the last sample's `active` with its angle.
export function drawModePanel(run, last) {
  const box = $("#active-mode-box");
  const mode = run.active?.mode;
  const canvas = $("#active-mode-canvas");
  canvas.hidden = mode === "assist_as_needed";
  const [pos, neg] = DIRECTIONS[run.motion];
  const results = run.activeResults || [];
  const lines = [];
  const torque = last?.patient_torque_nm ?? 0;
  if (mode === "isotonic") {
    const resist = run.active.resist_nm ?? 0;
    drawResistance(canvas, { torque, resist, max: Math.max(10, resist * 2.5, Math.abs(torque)), leftLabel: `← ${neg}`, rightLabel: `${pos} →` });
    const end = torque > 0 ? run.active.positive_deg : -run.active.negative_deg;
    const atEnd = atRangeEnd(run, last);
    const what = Math.abs(torque) <= resist ? "held still"
      : atEnd ? `at the end of the range (${angleWords(run.motion, end)})` : `the foot moves towards ${pushWords(run.motion, Math.sign(torque))}`;
    lines.push(line("isotonic-push", last ? `Push ${num(Math.abs(torque))} N·m against ${num(resist)} N·m: ${what}` : `Resistance ${num(resist)} N·m each way`));
    const count = (sign) => results.filter((r) => r.sign === sign).length;
    lines.push(line("isotonic-strokes", `Strokes done: ${count(1)} towards ${pos}, ${count(-1)} towards ${neg} (of ${run.active.repetitions} each way)`, "hint"));
  } else if (mode === "assist_as_needed") {
    const kMax = run.active.max_stiffness_nm_rad || 1;
    lines.push(line("assist-target", last && Number.isFinite(last.target)
      ? `Plan now: ${angleWords(run.motion, last.target)} · ankle: ${angleWords(run.motion, last.angle)}` : "The plan starts after the zero"));
    const k = last?.stiffness_nm_rad;
    lines.push(line("assist-help", Number.isFinite(k) && last?.phase === "interactive"
      ? `Help from the robot now: ${num((100 * k) / kMax, 0)} % of the most (${num(k, 0)} N·m/rad)` : "Help from the robot: full until the patient leads", "hint"));
    // Without an assessment of the motion the share counts the relaxed ankle as the patient's
    // work (about half for a relaxed patient): said so, no number.
    lines.push(line("assist-share", run.shareMeasurable === false ? `Patient's share of the work: ${SHARE_NOT_MEASURABLE}`
      : results.length
        ? `Patient's share of the work: ${results.map((r) => `repetition ${r.index + 1}: ${num(100 * r.patient_share, 0)} %`).join(" · ")}`
        : "Patient's share of the work: after the first repetition"));
  } else if (mode === "active_rom") {
    const rom = run.patient?.rom_limits_deg || {};
    const best = (sign, live) => Math.max(live, ...results.filter((r) => r.sign === sign).map((r) => r.active_rom_deg));
    const d = { pos: { passive: rom[pos], reached: best(1, reached.pos) }, neg: { passive: rom[neg], reached: best(-1, reached.neg) } };
    drawRangeBars(canvas, { ...d, now: last?.angle, leftLabel: `← ${neg}`, rightLabel: `${pos} →` });
    for (const [k, name] of [["pos", pos], ["neg", neg]]) {
      const share = d[k].passive ? ` (${num((100 * d[k].reached) / d[k].passive, 0)} % of the passive range)` : "";
      lines.push(line(`rom-${k}`, `${cap(name)}: reached ${num(d[k].reached)}° actively · passive ${num(d[k].passive)}°${share}`));
    }
  }
  $("#active-mode-lines").replaceChildren(...lines);
  box.hidden = !mode;
}

/// For the browser tests: the furthest reached each way so far (active range).
export const reachedProbe = () => ({ ...reached });
