// An active session's results (GET /sessions/{id}): the table of its mode (active_result_tables.js)
// and the line that sums it up (for hold and push and constant speed the best peak per direction
// with the agonist/antagonist ratio in words); the curves (torque against angle for constant
// speed, against time for hold and push), for active range the reached beside the passive range.
// Shown on the Run tab as a session ends and in the History tab's detail of a session.
import { get } from "./api.js";
import { DIRECTIONS, outcomeWords } from "./words.js";
import { MODE_NAME, activeWords } from "./active_words.js";
import { drawCurves, drawOnResize, drawRangeBars } from "./active_canvas.js";
import { passivityWords, resultTable, summaryWords } from "./active_result_tables.js";
import { shareMeasurable } from "./active_share.js";

export function el(tag, text, cls) {
  const e = document.createElement(tag);
  if (text !== undefined) e.textContent = text;
  if (cls) e.className = cls;
  return e;
}

/// Renders session `id`'s results into `box` (the stored session, with its curves: `session`
/// when the caller has it, else fetched); `heading` false leaves out the title and the program
/// (the History detail has its own).
export async function renderActiveResult(box, id, { heading = true, session = null } = {}) {
  const s = session ?? await get(`/sessions/${id}`);
  await shareMeasurable(s);
  const a = s.active;
  const motion = a.motion;
  const [pos, neg] = DIRECTIONS[motion];
  box.replaceChildren(...(heading ? [el("h2", `${MODE_NAME[a.mode]}: results`)] : []), el("p", activeWords(a), "hint"),
    ...(heading ? [el("p", outcomeWords(s), "outcome")] : []));
  box.appendChild(resultTable(s));
  const words = summaryWords(s);
  if (words) {
    const line = el("p", words, "big-line");
    line.setAttribute("data-testid", "active-ratio");
    box.appendChild(line);
  }
  const stop = passivityWords(s);
  if (stop) box.appendChild(el("p", stop, "error"));
  const rs = s.active_results;
  if (a.mode === "active_rom") {
    if (!rs.length) return s;
    const canvas = el("canvas", undefined, "active-gauge");
    canvas.setAttribute("data-testid", "active-rom-bars");
    box.appendChild(canvas);
    const one = (sign) => rs.find((r) => r.sign === sign) || {};
    const passive = (sign) => one(sign).passive_rom_deg;
    drawOnResize(canvas, () => drawRangeBars(canvas, { pos: { passive: passive(1), reached: one(1).active_rom_deg },
      neg: { passive: passive(-1), reached: one(-1).active_rom_deg }, now: null, leftLabel: `← ${neg}`, rightLabel: `${pos} →` }));
    return s;
  }
  const curves = rs.filter((r) => r.curve?.length).map((r) => ({ points: r.curve.map((p) => [a.mode === "isometric" ? p.t_s : p.angle_deg, p.torque_nm]) }));
  if (!curves.length) return s;  // the admittance modes record no curve
  const iso = a.mode === "isometric";
  const canvas = el("canvas", undefined, "active-canvas");
  box.appendChild(canvas);
  const xs = curves.flatMap((c) => c.points.map(([x]) => x)), ys = curves.flatMap((c) => c.points.map(([, y]) => y));
  drawOnResize(canvas, () => drawCurves(canvas, curves, {
    xRange: xs.length ? [Math.min(...xs), Math.max(...xs)] : [0, 1], yRange: [Math.min(-2, ...ys), Math.max(5, ...ys)],
    xLabel: iso ? "time in the contraction (s)" : `← ${neg} · angle (°) · ${pos} →`, yLabel: "torque (N·m)",
  }));
  return s;
}
