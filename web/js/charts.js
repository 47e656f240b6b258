// uPlot charts: the plan preview, the live plots (a rolling window, redrawn at most ten
// times a second) and the progress chart. Horizontal limit lines (ROM, force) are drawn by a
// hook, so that they stay visible whatever the data.
import { dateOnly, dateTime } from "./words.js";

const COLORS = ["#0b5cad", "#b3001b", "#17733a", "#a35a00", "#6a3d9a"];

/// Draws `label` at (x, y) (canvas pixels, baseline), moved down a line at a time while it
/// would overlap a label already drawn; records its box in `placed`.
function placeLabel(ctx, label, x, y, placed) {
  const w = ctx.measureText(label).width, h = 14 * devicePixelRatio;
  const left = ctx.textAlign === "right" ? x - w : x;
  const overlaps = (top) => placed.some((b) => left < b.left + b.w && b.left < left + w && top < b.top + b.h && b.top < top + h);
  let top = y - h + 3 * devicePixelRatio;
  for (let i = 0; i < 6 && overlaps(top); i++) top += h;
  placed.push({ left, top, w, h });
  ctx.fillText(label, x, top + h - 3 * devicePixelRatio);
}

function limitLines(getLimits, getMarks) {
  return {
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx;
        const placed = [];
        ctx.save();
        // Marks: vertical lines ({x, label}) and dots ({x, y}), e.g. an assessment's limits and
        // where the foot is now.
        for (const { x, y, label, color, row = 0 } of getMarks()) {
          const px = u.valToPos(x, "x", true);
          if (!Number.isFinite(px)) continue;
          ctx.strokeStyle = ctx.fillStyle = color || "#b3001b";
          if (Number.isFinite(y)) {
            const py = u.valToPos(y, "y", true);
            ctx.beginPath();
            ctx.arc(px, py, 7 * devicePixelRatio, 0, 2 * Math.PI);
            ctx.fill();
            continue;
          }
          ctx.setLineDash([4, 4]);
          ctx.lineWidth = 2;
          ctx.beginPath();
          ctx.moveTo(px, u.bbox.top);
          ctx.lineTo(px, u.bbox.top + u.bbox.height);
          ctx.stroke();
          ctx.font = `${Math.round(12 * devicePixelRatio)}px system-ui`;
          ctx.textAlign = x < 0 ? "left" : "right";
          // Row 0 at the bottom, row 1 at the top: clear of the horizontal lines' labels.
          placeLabel(ctx, label || "", px + (x < 0 ? 4 : -4) * devicePixelRatio,
            row ? u.bbox.top + 14 * devicePixelRatio : u.bbox.top + u.bbox.height - 6 * devicePixelRatio, placed);
        }
        ctx.setLineDash([8, 6]);
        ctx.lineWidth = 2;
        for (const { value, label, color } of getLimits()) {
          const y = u.valToPos(value, "y", true);
          if (!Number.isFinite(y)) continue;
          ctx.strokeStyle = color || "#b3001b";
          ctx.beginPath();
          ctx.moveTo(u.bbox.left, y);
          ctx.lineTo(u.bbox.left + u.bbox.width, y);
          ctx.stroke();
          ctx.fillStyle = ctx.strokeStyle;
          ctx.font = `${Math.round(12 * devicePixelRatio)}px system-ui`;
          ctx.textAlign = "right";
          placeLabel(ctx, label, u.bbox.left + u.bbox.width - 6, y - 6, placed);
        }
        ctx.restore();
        // The labels' boxes, in CSS pixels of the canvas, for the browser tests' overlap check.
        u.root.dataset.labels = JSON.stringify(placed.map((b) => [b.left, b.top, b.w, b.h].map((v) => v / devicePixelRatio)));
      }],
    },
  };
}

const clockText = (v) => {
  const s = Math.round(v), m = Math.floor(Math.abs(s) / 60), r = Math.abs(s) % 60;
  return `${s < 0 ? "−" : ""}${m}:${String(r).padStart(2, "0")}`;
};

/// xTime: x in seconds shown as m:ss; xDate: x in Unix seconds shown as dates; xValues: the
/// x ticks' text; xRange: the x scale's range; marks: vertical lines and dots (limitLines).
export function makeChart(el, { series, yLabel, limits = () => [], marks = () => [], xLabel = "s", range, xIncrs, xTime, xDate,
  xValues, xRange, xName, height = 220 }) {
  const width = () => Math.max(280, el.clientWidth || 600);
  const opts = {
    width: width(),
    height,
    legend: { show: true },
    cursor: { drag: { x: false, y: false } },
    scales: {
      x: { time: !!xDate, ...(xRange ? { range: xRange } : {}) },
      // The limit lines stay in view: a plot that hides the patient's limits would mislead.
      y: { range: range || ((u, lo, hi) => {
        const values = limits().map((l) => l.value).filter(Number.isFinite);
        const a = Math.min(lo ?? 0, ...values), b = Math.max(hi ?? 0, ...values);
        const pad = (b - a) * 0.08 || 1;
        return [a - pad, b + pad];
      }) },
    },
    axes: [{ label: xLabel, ...(xIncrs ? { incrs: xIncrs } : {}), ...(xValues ? { values: (u, vals) => vals.map(xValues) } : {}),
      ...(xTime ? { values: (u, vals) => vals.map(clockText), incrs: [1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1800, 3600] } : {}),
      // Dates as everywhere else on the screen (the tablet's format), far enough apart not to overlap.
      // Within two days the time too: ticks of one day would all read the same.
      ...(xDate ? { values: (u, vals) => {
        const t = vals.map(vals.at(-1) - vals[0] < 2 * 86400 ? dateTime : dateOnly);
        u.root.dataset.ticks = JSON.stringify(t);
        return t;
      }, space: 130 } : {}) },
    { label: yLabel }],
    series: [{ label: xName || (xDate ? "date" : "t"), ...(xTime ? { value: (u, v) => (v == null ? "--" : clockText(v)) } : {}),
      ...(xDate ? { value: (u, v) => (v == null ? "--" : dateTime(v)) } : {}),
      ...(xValues ? { value: (u, v) => (v == null ? "--" : xValues(v)) } : {}) }, ...series.map((s, i) => ({
      label: s.label, stroke: s.color || COLORS[i % COLORS.length], width: 2, dash: s.dash,
      // filled: larger filled dots (a distinct marker); ring: larger rings; without a line when noLine.
      points: { show: !!s.points, size: s.filled ? 13 : s.ring ? 17 : 9, ...(s.filled ? { fill: s.color, width: 2 } : {}),
        ...(s.ring ? { fill: "#ffffff", width: 3 } : {}), ...(s.noLine ? { space: 0 } : {}) },
      spanGaps: !!s.spanGaps, ...(s.noLine ? { paths: () => null } : {}),
    }))],
    plugins: [limitLines(limits, marks)],
  };
  const empty = [[], ...series.map(() => [])];
  const chart = new uPlot(opts, empty, el);
  const resize = new ResizeObserver(() => chart.setSize({ width: width(), height }));
  resize.observe(el);
  const destroy = chart.destroy.bind(chart);
  chart.destroy = () => { resize.disconnect(); destroy(); };  // a chart drawn again (a result view)
  return chart;
}

/// A live chart over the last `windowS` seconds of the session's own time (or, outside a
/// session, of the time since the page began receiving data).
export class LiveChart {
  constructor(el, spec, windowS = 30) {
    this.el = el;
    this.chart = makeChart(el, { xTime: true, xLabel: "time in session (min:s)", ...spec });
    this.windowS = windowS;
    this.cols = [[], ...spec.series.map(() => [])];
    this.dirty = false;
    this.points = 0;
    setInterval(() => this.flush(), 100);
  }

  push(t, values) {
    const last = this.cols[0].length ? this.cols[0][this.cols[0].length - 1] : -Infinity;
    if (t < last) this.clear();  // a new time origin (a new session, a daemon restart)
    this.cols[0].push(t);
    values.forEach((v, i) => this.cols[i + 1].push(v));
    while (this.cols[0].length && this.cols[0][0] < t - this.windowS)
      this.cols.forEach((c) => c.shift());
    this.points++;
    this.dirty = true;
  }

  clear() {
    this.cols.forEach((c) => (c.length = 0));
    this.dirty = true;
  }

  flush() {
    if (!this.dirty) return;
    this.dirty = false;
    this.chart.setData(this.cols);
  }

  setStale(stale) { this.el.classList.toggle("stale", stale); }
}
