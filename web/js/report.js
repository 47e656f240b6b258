// The printed report's parts beyond the sessions table (history.js prepareReport): the head with
// the clinic, the device, the therapists and the date range; the change from baseline per
// direction and ankle; the goals with their progress; the range chart as vector graphics (SVG,
// sharp at any print resolution, never a screen capture); and the signature block. Page numbers
// come from the print stylesheet (@page margin boxes).
import { measurements, progressWords } from "./goals.js";
import { sideShort, sideWords } from "./sides.js";
import { cap, dateTime, num } from "./words.js";

const SVG = "http://www.w3.org/2000/svg";
const el = (tag, text, cls) => { const e = document.createElement(tag); if (text !== undefined) e.textContent = text; if (cls) e.className = cls; return e; };
const sessionDate = (s) => s.started_at ?? s.created_at;
const dateOnly = (t) => new Date(t * 1000).toISOString().slice(0, 10);

/// The report's head: whose, where, by whom, over which dates.
export function reportHead(patient, sessions, clinic) {
  const head = el("header", undefined, "report-head");
  head.appendChild(el("h1", `Therapy report: patient ${patient.pseudonym}`));
  const ran = sessions.filter((s) => s.started_at);
  const dates = ran.map(sessionDate).sort((a, b) => a - b);
  const therapists = [...new Set(ran.map((s) => s.started_by).filter(Boolean))];
  const rows = [
    ["Clinic", clinic.name || "not named (an admin names the clinic on the Patients tab)"],
    ["Device", `${clinic.device_id} · ankled ${clinic.software_version}`],
    ["Therapist", therapists.length ? therapists.join(", ") : "—"],
    ["Sessions", dates.length ? `${dateOnly(dates[0])} to ${dateOnly(dates[dates.length - 1])} (${ran.length} run)` : "none run yet"],
    ["Affected ankle", sideWords(patient.affected_side)],
    ["Printed", dateTime(Date.now() / 1000)],
  ];
  const dl = el("dl", undefined, "report-facts");
  dl.dataset.testid = "report-facts";
  for (const [k, v] of rows) dl.append(el("dt", k), el("dd", v));
  head.appendChild(dl);
  return head;
}

function table(headers, rows, testid) {
  const t = el("table", undefined, "table");
  t.dataset.testid = testid;
  const tr = el("tr");
  for (const h of headers) tr.appendChild(el("th", h));
  const thead = el("thead");
  thead.appendChild(tr);
  const tbody = el("tbody");
  for (const r of rows) {
    const row = el("tr");
    for (const c of r) row.appendChild(el("td", c));
    tbody.appendChild(row);
  }
  t.append(thead, tbody);
  return t;
}

/// Change from baseline: per direction and ankle measured, the first measurement, the latest,
/// and the change; the normal range beside it. Null when nothing was measured.
export function baselineTable(sessions, details, normal) {
  const rows = [];
  for (const direction of ["plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"]) {
    for (const side of ["left", "right", "unknown"]) {
      const { deg } = measurements({ direction, side }, sessions.filter((s) => s.side === side), details);
      if (!deg.length) continue;
      const first = deg[0], last = deg[deg.length - 1];
      const change = last.value - first.value;
      const n = normal.find((r) => r.direction === direction);
      rows.push([cap(direction), sideShort(side), `${num(first.value)}° (${first.what}, ${dateOnly(first.at)})`,
        `${num(last.value)}° (${last.what}, ${dateOnly(last.at)})`, deg.length > 1 ? `${change >= 0 ? "+" : "−"}${num(Math.abs(change))}°` : "—",
        n && n.deg !== null ? `${num(n.deg)}°${n.beyond_device ? ` (beyond the device's ${num(n.device_deg)}°)` : ""}` : "—"]);
    }
  }
  return rows.length ? table(["Direction", "Ankle", "Baseline", "Latest", "Change", "Normal"], rows, "report-baseline") : null;
}

/// The goals with their progress, as lines.
export function goalsList(goals, sessions, details) {
  if (!goals.length) return null;
  const ul = el("ul", undefined, "report-goals");
  for (const g of goals) {
    const m = measurements(g, sessions, details);
    const parts = [];
    if (g.target_deg !== null) parts.push(progressWords(g.target_deg, m.deg, "°", 1).text);
    if (g.target_torque_nm !== null) parts.push(progressWords(g.target_torque_nm, m.nm, "N·m", 1).text);
    const target = [g.target_deg !== null ? `${num(g.target_deg)}°` : null, g.target_torque_nm !== null ? `${num(g.target_torque_nm)} N·m` : null].filter(Boolean).join(" and ");
    ul.appendChild(el("li", `${cap(g.direction)} ${target}, ${sideWords(g.side).toLowerCase()}, by ${g.due_date}: ${parts.join("; ")}` +
      `${g.beyond_device ? ` (beyond this device's range of ${num(g.device_deg)}°: measured by hand)` : ""}`));
  }
  return ul;
}

/// A chart as SVG: `series` [{x, y, color, filled, ring}] (filled, ring: dots or rings only), `lines` horizontal
/// lines ({value, label, color}), dates along x (Unix s), `unit` after the y ticks.
export function chartSvg({ series, lines = [], unit = "", title, testid }) {
  const W = 680, H = 240, L = 48, R = 12, T = 12, B = 34;
  const xs = series.flatMap((s) => s.x);
  const ys = [...series.flatMap((s) => s.y), ...lines.map((l) => l.value)].filter(Number.isFinite);
  if (!ys.length) ys.push(0, 1);
  const [x0, x1] = xs.length ? [Math.min(...xs), Math.max(...xs)] : [0, 1];
  const [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  const pad = (y1 - y0) * 0.08 || 1;
  const px = (x) => L + (x1 > x0 ? ((x - x0) / (x1 - x0)) * (W - L - R) : (W - L - R) / 2);
  const py = (y) => T + ((y1 + pad - y) / (y1 - y0 + 2 * pad)) * (H - T - B);
  const svg = document.createElementNS(SVG, "svg");
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("role", "img");
  svg.dataset.testid = testid;
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (text !== undefined) e.textContent = text;
    svg.appendChild(e);
    return e;
  };
  add("title", {}, title);
  add("rect", { x: L, y: T, width: W - L - R, height: H - T - B, fill: "none", stroke: "#8895a2" });
  const span = y1 - y0 + 2 * pad;
  const step = [0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50].find((x) => span / x <= 8) || 100;
  for (let v = Math.ceil((y0 - pad) / step) * step; v <= y1 + pad; v += step) {
    add("line", { x1: L, x2: W - R, y1: py(v), y2: py(v), stroke: "#e3e8ee" });
    add("text", { x: L - 4, y: py(v) + 4, "text-anchor": "end", "font-size": 10 }, `${num(v, step < 1 ? 1 : 0)}${unit}`);
  }
  for (const { value, label, color } of lines) {
    add("line", { x1: L, x2: W - R, y1: py(value), y2: py(value), stroke: color || "#b3001b", "stroke-dasharray": "8 6", "stroke-width": 1.5 });
    add("text", { x: W - R - 4, y: py(value) - 4, "text-anchor": "end", "font-size": 10, fill: color || "#b3001b" }, label);
  }
  for (const { x, y, color, filled, ring } of series) {
    const pts = x.map((t, i) => [t, y[i]]).filter(([, v]) => Number.isFinite(v));
    if (!filled && !ring && pts.length > 1) add("polyline", { points: pts.map(([t, v]) => `${px(t)},${py(v)}`).join(" "), fill: "none", stroke: color, "stroke-width": 2 });
    for (const [t, v] of pts) add("circle", { cx: px(t), cy: py(v), r: filled ? 5 : ring ? 6.5 : 3.5, fill: filled ? color : "#fff", stroke: color, "stroke-width": ring ? 2.5 : 2 });
  }
  if (xs.length) {
    add("text", { x: L, y: H - 14, "font-size": 10 }, dateOnly(x0));
    if (x1 > x0) add("text", { x: W - R, y: H - 14, "text-anchor": "end", "font-size": 10 }, dateOnly(x1));
  }
  add("text", { x: (L + W - R) / 2, y: H - 2, "text-anchor": "middle", "font-size": 10 }, "date");
  return svg;
}

/// The range chart of History (`shown`: {x, pos, neg, assessed}) with its limit and normal lines.
export function progressSvg(shown, lines, [pos, neg]) {
  return chartSvg({
    title: `Range reached over time: ${pos} (+) and ${neg} (−)`, unit: "°", lines, testid: "report-chart",
    series: [{ x: shown.x, y: shown.pos, color: "#0b5cad" }, { x: shown.x, y: shown.neg, color: "#a35a00" },
      { x: shown.assessed.x, y: shown.assessed.pos, color: "#0b5cad", filled: true },
      { x: shown.assessed.x, y: shown.assessed.neg, color: "#a35a00", filled: true },
      // Another robot's ranges: rings, not joined (history_robots.js).
      ...(shown.otherRobots ? [{ x: shown.otherRobots.x, y: shown.otherRobots.pos, color: "#0b5cad", ring: true },
        { x: shown.otherRobots.x, y: shown.otherRobots.neg, color: "#a35a00", ring: true }] : [])],
  });
}

/// The signature block: who signs, and a line for it.
export function signatureBlock() {
  const box = el("section", undefined, "report-signature");
  box.dataset.testid = "report-signature";
  const line = el("p", undefined, "signature-line");
  line.append(el("span", "Therapist: ________________________"), el("span", "Signature: ________________________"), el("span", "Date: ______________"));
  box.append(el("p", "Reviewed and signed:"), line);
  return box;
}
