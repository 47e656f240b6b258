// The patient's record of active training on the "Strength & games" tab, from their active
// sessions (GET /sessions/{id} each): left beside right where both sides were tested (the best
// peak of the strength tests, the active range reached), the progress session by session of the
// best peaks and the work, and the active range over sessions beside the passive range.
import { get } from "./api.js";
import { $, tableRow } from "./ui.js";
import { DIRECTIONS, cap, dateTime, num } from "./words.js";
import { MODE_NAME, isActiveKind } from "./active_words.js";
import { drawCurves, drawOnResize } from "./active_canvas.js";
import { el } from "./active_results.js";

const STRENGTH = new Set(["isometric", "isokinetic", "isotonic"]);
const WORK = new Set(["isokinetic", "isotonic", "assist_as_needed"]);
const when = (s) => dateTime(s.started_at ?? s.created_at);
/// A direction's best peak as shown: a patient who pushed only the other way (a negative peak,
/// the signed torque towards the way asked) pushed 0 N·m this way, as the results table says.
const bestPeak = (d) => Math.max(0, d.best_peak_nm);

/// The patient's active sessions with their results, newest first (at most `n`).
async function activeSessions(patient, n = 16) {
  const list = (await get(`/sessions?patient_id=${patient.id}`)).filter((s) => isActiveKind(s.kind)).slice(0, n);
  return Promise.all(list.map((s) => get(`/sessions/${s.id}`)));
}

function table(testid, head) {
  const t = el("table", undefined, "table");
  t.setAttribute("data-testid", testid);
  const tr = document.createElement("tr");
  tr.append(...head.map((h) => el("th", h)));
  t.createTHead().appendChild(tr);
  return [t, t.createTBody()];
}

/// An active range session's reach in direction `sign`: {active, passive} or null.
function romOf(s, sign) {
  const r = s.active_results.find((x) => x.sign === sign);
  return r ? { active: r.active_rom_deg, passive: r.passive_rom_deg } : null;
}

/// Left and right: the latest session of each side per test and motion.
function sidesTable(sessions) {
  const [t, body] = table("strength-sides", ["Test", "Direction", "Left", "Right", "Right ÷ left"]);
  const groups = new Map();
  for (const s of sessions.filter((x) => STRENGTH.has(x.active.mode) || x.active.mode === "active_rom")) {
    const key = `${s.active.mode}|${s.active.motion}`;
    const g = groups.get(key) || {};
    if (!g[s.active.side]) g[s.active.side] = s;  // newest first
    groups.set(key, g);
  }
  for (const [key, g] of groups) {
    const [mode, motion] = key.split("|");
    const rom = mode === "active_rom";
    for (const [d, sign, name] of [["positive", 1, DIRECTIONS[motion][0]], ["negative", -1, DIRECTIONS[motion][1]]]) {
      const value = (s) => (!s ? null : rom ? (romOf(s, sign)?.active ?? null) : s.active_summary[d].count ? bestPeak(s.active_summary[d]) : null);
      const unit = rom ? "°" : " N·m";
      const l = value(g.left), r = value(g.right);
      if (l === null && r === null) continue;  // not this way on either side (e.g. strokes one way only)
      body.appendChild(tableRow([MODE_NAME[mode], cap(name), l === null ? "not tested" : `${num(l)}${unit}`,
        r === null ? "not tested" : `${num(r)}${unit}`, l && r ? num(r / l, 2) : "—"]));
    }
  }
  return body.children.length ? t : null;
}

/// The sessions a progress chart may join into one line: those of the newest one's test, motion
/// and foot (a left and a right ankle, or two tests, are not one patient's progress), oldest first.
function comparable(ordered) {
  const last = ordered[ordered.length - 1];
  return ordered.filter((s) => s.active.mode === last.active.mode && s.active.motion === last.active.motion && s.active.side === last.active.side);
}
const footWords = (side) => (side === "left" || side === "right" ? `${side} foot` : "foot not said");

/// A chart of `series` ({points, color}) over the sessions, y from 0 to a little above the most.
function sessionChart(box, testid, heading, series, yLabel) {
  const canvas = el("canvas", undefined, "active-canvas");
  canvas.setAttribute("data-testid", testid);
  canvas.dataset.sessions = String(series[0].points.length);
  box.append(el("p", heading, "hint"), canvas);
  const ys = series.flatMap((c) => c.points.map(([, y]) => y));
  drawOnResize(canvas, () => drawCurves(canvas, series, {
    xRange: [1, Math.max(2, series[0].points.length)], yRange: [0, 1.1 * Math.max(5, ...ys)], xLabel: "session", yLabel,
  }));
}

/// The strength tests and guided sessions, oldest first: best peaks each way and the work.
function progress(box, sessions) {
  const ordered = sessions.filter((s) => s.active.mode !== "active_rom").reverse();
  if (!ordered.length) return;
  const [t, body] = table("strength-progress", ["When", "Test", "Side", "Best peak +", "Best peak −", "Work"]);
  for (const s of ordered) {
    const m = s.active_summary, [pos, neg] = DIRECTIONS[s.active.motion];
    body.appendChild(tableRow([when(s), MODE_NAME[s.active.mode], s.active.side,
      m.positive.count ? `${num(bestPeak(m.positive))} N·m ${pos}` : "—", m.negative.count ? `${num(bestPeak(m.negative))} N·m ${neg}` : "—",
      WORK.has(s.active.mode) ? `${num(m.positive.work_j + m.negative.work_j)} J` : "—"]));
  }
  box.append(el("h3", "Progress: best peak per session"));
  const same = comparable(ordered), latest = same[same.length - 1].active;
  if (same.length >= 2) {  // one session is no progress yet: its numbers only
    const [pos, neg] = DIRECTIONS[latest.motion];
    const pts = (d) => same.map((s, i) => [i + 1, s.active_summary[d].count ? bestPeak(s.active_summary[d]) : 0]);
    sessionChart(box, "strength-progress-chart", `${MODE_NAME[latest.mode]}, ${footWords(latest.side)} (N·m): blue ${pos}, orange ${neg}`,
      [{ points: pts("negative"), color: "#a35a00" }, { points: pts("positive"), color: "#0b5cad" }], "N·m");
  }
  box.append(t);
}

/// The active range sessions, oldest first: reached each way beside the passive range.
function activeRange(box, sessions) {
  const ordered = sessions.filter((s) => s.active.mode === "active_rom").reverse();
  box.appendChild(el("h3", "Active range of motion"));
  if (!ordered.length) {
    box.appendChild(el("p", "No active range session yet: choose “Active range” above to measure how far the patient moves the foot by themselves.", "hint"));
    return;
  }
  const cell = (s, sign) => {
    const r = romOf(s, sign);
    return r ? `${num(r.active)}° of ${num(r.passive)}° passive` : "not tried";
  };
  const [t, body] = table("strength-rom", ["When", "Motion", "Side", "Positive way (+)", "Negative way (−)"]);
  for (const s of ordered) {
    const [p, n] = DIRECTIONS[s.active.motion];
    body.appendChild(tableRow([when(s), `${p} / ${n}`, s.active.side, `${p}: ${cell(s, 1)}`, `${n}: ${cell(s, -1)}`]));
  }
  const same = comparable(ordered), latest = same[same.length - 1].active;
  if (same.length >= 2) {
    const [pos, neg] = DIRECTIONS[latest.motion];
    const series = (sign, key) => same.map((s, i) => [i + 1, romOf(s, sign)?.[key] ?? 0]);
    sessionChart(box, "strength-rom-chart", `Reached actively, ${footWords(latest.side)} (°): blue ${pos}, orange ${neg}; grey, the passive range each way.`,
      [{ points: series(1, "passive"), color: "#9aa0a6" }, { points: series(-1, "passive"), color: "#9aa0a6" },
        { points: series(-1, "active"), color: "#a35a00" }, { points: series(1, "active"), color: "#0b5cad" }], "°");
  }
  box.append(t);
}

/// The "Strength & games" tab's record of `patient`.
export async function loadStrength(patient) {
  const sessions = (await activeSessions(patient)).filter((s) => s.active_results?.length);
  const box = $("#strength");
  box.replaceChildren(el("h2", `Strength and active range of ${patient.pseudonym}`));
  if (!sessions.length) {
    box.appendChild(el("p", "No active session with results yet.", "hint"));
    return;
  }
  const sides = sidesTable(sessions);
  if (sides) box.append(el("h3", "Left and right (latest of each)"), sides);
  progress(box, sessions);
  activeRange(box, sessions);
}
