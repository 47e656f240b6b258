// The History tab: per session its date, length, therapist, exercise, outcome with the stop
// reason, pain before and after and notes; progress over dates in both directions of the
// axis (with the planned angles and the patient's limits), smoothness on its own chart; a
// CSV per session whose first lines say whose recording it is; a printable report. Range
// assessments are listed with their result, marked on the progress chart and open their result
// view (assessview.js) with "Use as new limits".
import { auth, download, fetchText, get, patch, saveText } from "./api.js";
import { renderResult } from "./assessview.js";
import { MODE_NAME, activeWords } from "./active_words.js";
import { renderActiveResult } from "./active_results.js";
import { csvCell as q } from "./csv.js";
import { makeChart } from "./charts.js";
import { initFhirExport, showFhirExport } from "./fhir.js";
import { otherRobotRow, otherRobotsProgress, otherRobotsSessions } from "./history_robots.js";
import { initGoals, loadGoals, loadNormalRanges, normalLines, normalRanges } from "./goals.js";
import { baselineTable, chartSvg, goalsList, progressSvg, reportHead, signatureBlock } from "./report.js";
import { comparisonTable, sideComparison, sideShort, sideWords } from "./sides.js";
import { $, banner, fillPain, state, tableRow } from "./ui.js";
import {
  DIRECTIONS, MOTION_NAME, PROFILE_NAME, assessmentSummary, assessmentWords, cap, dateTime, duration, isoDateTime, motionOf, num, outcomeWords,
  painText, planWords,
} from "./words.js";
import { errorWords } from "./errors.js";

let sessions = [], others = [], details = new Map(), progressChart = null, smoothChart = null, limitLines = [];
let selected = null, shown = { x: [], pos: [], neg: [], assessed: { x: [], pos: [], neg: [] } };
/// What the progress chart shows (for the browser tests).
export const progressData = () => shown;
const mean = (v) => (v.length ? v.reduce((a, b) => a + b, 0) / v.length : null);
const sessionDate = (s) => s.started_at ?? s.created_at;
const isAssessment = (s) => s.kind === "assessment";
/// What a session did, in one line: its plan, or "Range assessment: …" with what it found.
const exerciseWords = (s) => (isAssessment(s)
  ? `Range assessment: ${s.assessment_result ? assessmentSummary(s.assessment_result) : "no result yet"}`
  : s.active ? activeWords(s.active) : planWords(s.plan));
/// An assessment's angle found in a direction (+1, −1), or null.
const assessedDeg = (s, sign) => s.assessment_result?.directions.find((d) => d.sign === sign)?.reached_deg ?? null;

/// The session's length: from its start to its end, or what it ran.
function lengthOf(s) {
  if (s.started_at && s.ended_at) return s.ended_at - s.started_at;
  return s.progress?.elapsed_s || null;
}

export async function loadHistory() {
  const p = state.patient;
  showFhirExport();
  $("#history-rows").replaceChildren();
  $("#history-detail").hidden = true;
  $("#history-message").textContent = p ? "" : "Choose a patient on the Patients tab to see their sessions and print their report.";
  if (!p) return;
  [sessions, others] = await Promise.all([get(`/sessions?patient_id=${p.id}`), otherRobotsSessions(p.id)]);
  const rows = $("#history-rows");
  let other = 0;
  for (const s of sessions) {
    // The other robots' sessions in date order among this robot's.
    while (other < others.length && (others[other].at ?? 0) > (sessionDate(s) ?? 0)) rows.appendChild(otherRobotRow(others[other++]));
    const csv = document.createElement("button");
    csv.className = "btn"; csv.textContent = "CSV"; csv.dataset.testid = "csv";
    csv.addEventListener("click", (ev) => {
      ev.stopPropagation();
      downloadCsv(s).catch((e) => banner("info", "csv", "No recording to save", errorWords(e)));
    });
    const tr = tableRow([dateTime(sessionDate(s)), sideShort(s.side), s.started_at ? duration(lengthOf(s)) : "—", s.started_by || "—",
      exerciseWords(s), outcomeWords(s), painText(s), s.notes || "", s.started_at ? csv : ""]);  // no recording before a start
    tr.dataset.session = s.id;
    tr.addEventListener("click", () => showSession(s.id));
    rows.appendChild(tr);
  }
  for (const o of others.slice(other)) rows.appendChild(otherRobotRow(o));
  // Motions this patient trained here and on the other robots, newest first: the chart shows one axis at a time.
  const select = $("#history-motion");
  const motions = [...new Set([...sessions.map(motionOf), ...others.filter((o) => o.plotted).map((o) => o.motion)])].filter((m) => MOTION_NAME[m]);
  if (!motions.length) motions.push("plantarflexion_dorsiflexion");
  const keep = motions.includes(select.value) ? select.value : motions[0];
  select.replaceChildren(...motions.map((m) => new Option(MOTION_NAME[m], m)));
  select.value = keep;
  // The list carries no repetitions: read them for the sessions that ran (at most 60).
  const ran = sessions.filter((s) => s.progress.cycle > 0).slice(0, 60);
  await Promise.all(ran.filter((s) => !details.has(s.id) || s.state === "running" || s.state === "paused")
    .map(async (s) => details.set(s.id, await get(`/sessions/${s.id}`))));
  await loadNormalRanges();
  drawCharts();
  await loadGoals(sessions, details);
}

/// The left/right comparison of the motion shown, or nothing when no ankle was assessed.
function sideCompare(motion) {
  const cmp = sideComparison(sessions.filter(isAssessment), motion, DIRECTIONS[motion], state.patient.affected_side);
  return cmp.rows.length ? comparisonTable(cmp, state.patient.affected_side, (x) => `${x.toFixed(1)}°`, (s) => dateTime(sessionDate(s))) : null;
}

/// The repetitions that compare across sessions: the warm-up's smaller ones are left out.
const comparable = (s) => s.repetitions.filter((r) => !r.warmup);
/// Ended by a safety stop (the e-stop among them): its range is not the patient's progress.
const safetyStopped = (s) => s.state === "aborted";

function drawCharts() {
  const motion = $("#history-motion").value || "plantarflexion_dorsiflexion";
  const [pos, neg] = DIRECTIONS[motion];
  const compare = sideCompare(motion);
  $("#side-compare").replaceChildren(...(compare ? [compare] : []));
  $("#side-compare-card").hidden = !compare;
  const ran = sessions.filter((s) => !isAssessment(s) && motionOf(s) === motion && details.get(s.id)?.repetitions.length)
    .map((s) => details.get(s.id)).reverse();  // oldest first
  const plotted = ran.filter((s) => comparable(s).length);
  const done = plotted.filter((s) => !safetyStopped(s)), stopped = plotted.filter(safetyStopped);
  const warmupOnly = ran.length - plotted.length;
  const assessed = sessions.filter((s) => isAssessment(s) && motionOf(s) === motion && s.assessment_result?.directions.length).reverse();
  const best = (s, key) => Math.max(...comparable(s).map((r) => r[key]));
  const rom = state.patient.rom_limits_deg;
  const normals = normalLines([pos, neg]);
  limitLines = [
    { value: rom[pos], label: `${pos} limit ${num(rom[pos])}°` },
    { value: -rom[neg], label: `${neg} limit ${num(rom[neg])}°` },
    ...normals.lines,
  ];
  $("#progress-beyond").textContent = normals.notes.join(" ");
  $("#progress-beyond").hidden = !normals.notes.length;
  if (!progressChart)
    progressChart = makeChart($("#chart-progress"), {
      xDate: true, xLabel: "date", yLabel: "°", limits: () => limitLines, xRange: dayAround,
      series: [
        { label: `${pos} reached`, points: true, color: "#0b5cad" },
        { label: `${neg} reached`, points: true, color: "#a35a00" },
        { label: "planned", dash: [6, 4], color: "#6a7a8a" },
        { label: "planned", dash: [6, 4], color: "#6a7a8a" },
        { label: `${pos} assessed`, points: true, filled: true, noLine: true, color: "#0b5cad" },
        { label: `${neg} assessed`, points: true, filled: true, noLine: true, color: "#a35a00" },
        { label: "ended by a safety stop", points: true, filled: true, noLine: true, color: "#b3001b" },
        { label: "ended by a safety stop", points: true, filled: true, noLine: true, color: "#b3001b" },
        // Another robot's sessions and assessments: large rings, not joined into this robot's line.
        { label: `${pos} on another robot`, points: true, ring: true, noLine: true, color: "#0b5cad" },
        { label: `${neg} on another robot`, points: true, ring: true, noLine: true, color: "#a35a00" },
      ].map((sr) => ({ ...sr, spanGaps: true })),
    });
  // Series labels follow the motion shown.
  progressChart.series[1].label = `${pos} reached`;
  progressChart.series[2].label = `${neg} reached`;
  progressChart.series[5].label = `${pos} assessed`;
  progressChart.series[6].label = `${neg} assessed`;
  progressChart.series[9].label = `${pos} on another robot`;
  progressChart.series[10].label = `${neg} on another robot`;
  const elsewhere = otherRobotsProgress(others, motion);
  // One date axis for all: therapy sessions, those a safety stop ended, assessments, the other
  // robots' ranges, each a gap in the others' series.
  const rows = [
    ...done.map((s) => [sessionDate(s), best(s, "rom_positive_deg"), -best(s, "rom_negative_deg"), s.plan.amplitude_deg,
      -(s.plan.amplitude_neg_deg ?? s.plan.amplitude_deg), null, null, null, null, null, null]),
    ...stopped.map((s) => [sessionDate(s), null, null, null, null, null, null, best(s, "rom_positive_deg"), -best(s, "rom_negative_deg"), null, null]),
    ...assessed.map((s) => [sessionDate(s), null, null, null, null, assessedDeg(s, 1), assessedDeg(s, -1) === null ? null : -assessedDeg(s, -1),
      null, null, null, null]),
    ...elsewhere.x.map((x, i) => [x, null, null, null, null, null, null, null, null, elsewhere.pos[i], elsewhere.neg[i]]),
  ].sort((a, b) => a[0] - b[0]);
  progressChart.setData(rows[0] ? rows[0].map((_, i) => rows.map((r) => r[i])) : Array.from({ length: 11 }, () => []));
  $("#progress-note").textContent = [
    stopped.length ? `Red dots: ${stopped.length} session${stopped.length === 1 ? "" : "s"} ended by a safety stop (the emergency stop or a fault), not joined into the line.` : "",
    warmupOnly ? `${warmupOnly} session${warmupOnly === 1 ? "" : "s"} ended during the warm-up: not plotted.` : "",
    elsewhere.x.length ? `Rings: ${otherWords(elsewhere)} on ${elsewhere.robots.length === 1 ? `robot ${elsewhere.robots[0]}` : `robots ${elsewhere.robots.join(", ")}`}, not joined into this robot's line.` : "",
  ].filter(Boolean).join(" ");
  if (!smoothChart)
    smoothChart = makeChart($("#chart-smooth"), {
      xDate: true, xLabel: "date", yLabel: "smoothness", xRange: dayAround,
      series: [{ label: "smoothness", points: true, color: "#6a3d9a" }],
    });
  smoothChart.setData([plotted.map(sessionDate), plotted.map((s) => mean(comparable(s).flatMap((r) => r.sparc)))]);
  shown = {
    x: done.map(sessionDate), pos: done.map((s) => best(s, "rom_positive_deg")), neg: done.map((s) => -best(s, "rom_negative_deg")),
    stopped: { x: stopped.map(sessionDate), pos: stopped.map((s) => best(s, "rom_positive_deg")), neg: stopped.map((s) => -best(s, "rom_negative_deg")) },
    warmupOnly,
    smooth: done.map((s) => mean(comparable(s).flatMap((r) => r.sparc))),
    assessed: { x: assessed.map(sessionDate), pos: assessed.map((s) => assessedDeg(s, 1)), neg: assessed.map((s) => (assessedDeg(s, -1) === null ? null : -assessedDeg(s, -1))) },
    otherRobots: elsewhere,
  };
  $("#chart-progress").dataset.otherRobots = String(elsewhere.x.length);
  $("#chart-progress").dataset.sessions = String(plotted.length);
  $("#chart-progress").dataset.assessments = String(assessed.length);
  $("#chart-smooth").dataset.sessions = String(plotted.length);
}
$("#history-motion").addEventListener("change", drawCharts);
/// The date axis: three days around a single date, ticked by day (uPlot spans years around one
/// point; a day's range put a time's tick on the edge, clipped); else the dates'.
function dayAround(u, min, max) {
  const xs = u.data[0].filter(Number.isFinite);
  if (!xs.length) return [min, max];
  const lo = Math.min(...xs), hi = Math.max(...xs);
  return hi - lo < 60 ? [lo - 1.5 * 86400, hi + 1.5 * 86400] : [lo, hi];
}
const plural = (n, one) => `${n} ${one}${n === 1 ? "" : "s"}`;
/// "2 sessions and 1 assessment" of the other robots on the chart.
const otherWords = (o) => [o.sessions ? plural(o.sessions, "session") : "", o.assessments ? plural(o.assessments, "assessment") : ""]
  .filter(Boolean).join(" and ");

async function showSession(id) {
  const s = await get(`/sessions/${id}`);
  details.set(id, s);
  selected = s;
  for (const tr of $("#history-rows").children) tr.classList.toggle("selected", tr.dataset.session === String(id));
  const [pos, neg] = DIRECTIONS[motionOf(s)];
  $("#history-detail").hidden = false;
  $("#history-reps-table").hidden = isAssessment(s) || !!s.active;
  $("#history-assessment").hidden = !isAssessment(s);
  $("#history-active").hidden = !s.active;
  $("#history-detail-title").textContent = isAssessment(s) ? `${dateTime(sessionDate(s))} · ${sideWords(s.side)} · Range assessment · ${outcomeWords(s)}`
    : s.active ? `${dateTime(sessionDate(s))} · ${sideWords(s.side)} · ${MODE_NAME[s.active.mode]} · ${outcomeWords(s)}`
      : `${dateTime(sessionDate(s))} · ${sideWords(s.side)} · ${outcomeWords(s)} · ${s.repetitions.length} repetition${s.repetitions.length === 1 ? "" : "s"}` +
        (s.continues_session_id ? ` · the rest of session ${s.continues_session_id}` : "") +
        (s.continued_by_session_id ? ` · its rest: session ${s.continued_by_session_id}` : "");
  if (isAssessment(s)) renderResult($("#history-assessment"), s, state.patient);
  // An active session's results as the Run tab showed them (its program is in the list's row).
  if (s.active) await renderActiveResult($("#history-active"), id, { heading: false, session: s });
  for (const th of $("#history-detail").querySelectorAll("th[data-dir]"))
    th.textContent = `${cap(th.dataset.dir === "pos" ? pos : neg)} reached`;
  const body = $("#history-reps");
  body.replaceChildren();
  for (const r of s.repetitions) {
    const tr = tableRow([r.index + 1, `${r.rom_positive_deg.toFixed(1)}°`, `${r.rom_negative_deg.toFixed(1)}°`,
      `${r.peak_force_n.toFixed(0)} N`, `${(r.constant_speed_fraction * 100).toFixed(0)} %`, num(mean(r.sparc), 2), String(r.fluctuations)]);
    tr.lastChild.classList.add("detail");
    body.appendChild(tr);
  }
  const f = $("#history-notes");
  f.elements.pain_before.value = s.pain_before ?? "";
  f.elements.pain_after.value = s.pain_after ?? "";
  f.elements.notes.value = s.notes || "";
}

$("#history-notes").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  if (!selected) return;
  const f = ev.target.elements;
  try {
    await patch(`/sessions/${selected.id}`, {
      notes: f.notes.value, pain_before: f.pain_before.value === "" ? null : Number(f.pain_before.value),
      pain_after: f.pain_after.value === "" ? null : Number(f.pain_after.value),
    });
    const id = selected.id;
    await loadHistory();
    await showSession(id);
  } catch (e) {
    banner("info", "notes", "The notes were not saved", errorWords(e));
  }
});

/// The recording with a header a clinic can file: patient, session, dates, plan and units.
async function downloadCsv(s) {
  const text = await fetchText(`/sessions/${s.id}/telemetry.csv`);
  const [pos, neg] = DIRECTIONS[motionOf(s)];
  const program = isAssessment(s)
    ? `# assessment,${q(`${MOTION_NAME[motionOf(s)]}; ${assessmentWords(s.assessment)}; found: ${assessmentSummary(s.assessment_result)}`)}`
    : s.active ? `# active,${q(`${MOTION_NAME[s.active.motion]}; ${activeWords(s.active)}`)}`
    : `# plan,${q(`${MOTION_NAME[motionOf(s)]}; ${planWords(s.plan)}; ${PROFILE_NAME[s.plan.profile] || s.plan.profile}; time to full speed ${s.plan.ramp_s} s; hold ${s.plan.hold_s ?? 0} s`)}`;
  const head = [
    `# patient,${q(state.patient.pseudonym)}`,
    `# session,${s.id}`,
    `# started,${q(isoDateTime(s.started_at))},ended,${q(isoDateTime(s.ended_at))},therapist,${q(s.started_by || "")}`,
    program,
    `# ankle,${q(sideWords(s.side))}`,
    `# outcome,${q(outcomeWords(s))},pain before,${s.pain_before ?? ""},pain after,${s.pain_after ?? ""}`,
    `# notes,${q(s.notes || "")}`,
    `# units,${q(`t_s: seconds since the session started; planned_ and measured_ angle: degrees, + ${pos}, − ${neg}; speed °/s; displacement mm; force N; torque, resistance N·m`)}`,
  ];
  saveText(`${head.join("\n")}\n${text}`, `session-${s.id}-${state.patient.pseudonym}.csv`);
}

/// The printable report of the patient (shown by the print stylesheet only): its head, the
/// allowed and normal ranges, change from baseline, left and right, goals, the range chart as
/// SVG (report.js), every session, and the signature block.
export async function prepareReport() {
  await loadHistory();
  const p = state.patient;
  const r = $("#report");
  r.replaceChildren();
  const h = (tag, text, cls) => { const e = document.createElement(tag); e.textContent = text; if (cls) e.className = cls; r.appendChild(e); return e; };
  const [clinic, goals] = await Promise.all([get("/clinic"), get(`/patients/${p.id}/goals`)]);
  r.appendChild(reportHead(p, sessions, clinic));
  const rom = p.rom_limits_deg;
  h("p", `Allowed range: plantarflexion ${num(rom.plantarflexion)}°, dorsiflexion ${num(rom.dorsiflexion)}°, inversion ${num(rom.inversion)}°, ` +
    `eversion ${num(rom.eversion)}°, adduction ${num(rom.adduction)}°, abduction ${num(rom.abduction)}° · largest force ${num(p.force_limit_n, 0)} N`);
  const normal = normalRanges().filter((n) => n.deg !== null);
  if (normal.length) h("p", `Normal ranges: ${normal.map((n) => `${n.direction} ${num(n.deg)}° (${n.source})`).join(", ")}.`, "hint");
  const baseline = baselineTable(sessions, details, normalRanges());
  if (baseline) { h("h2", "Change from baseline"); r.appendChild(baseline); }
  const motion = $("#history-motion").value || "plantarflexion_dorsiflexion";
  const compare = sideCompare(motion);
  if (compare) { h("h2", p.affected_side === "unknown" ? "Left and right" : `Left and right (affected: ${sideShort(p.affected_side).toLowerCase()})`); r.appendChild(compare); }
  const goalList = goalsList(goals, sessions, details);
  if (goalList) { h("h2", "Goals"); r.appendChild(goalList); }
  const [pos, neg] = DIRECTIONS[motion];
  const fig = document.createElement("figure");
  const caption = document.createElement("figcaption");
  caption.textContent = `Range reached over time: blue, ${pos} reached (+); orange, ${neg} reached (−); filled dots, range assessments; ` +
    `${shown.otherRobots?.x.length ? "large rings, sessions and assessments on another robot; " : ""}red dashed, the patient's limits; green dashed, the normal ranges.`;
  fig.append(progressSvg(shown, limitLines, [pos, neg]), caption);
  h("h2", "Range reached over time");
  r.appendChild(fig);
  const smooth = document.createElement("figure");
  const smoothCaption = document.createElement("figcaption");
  smoothCaption.textContent = "Smoothness over time: closer to 0 is smoother (a steadier speed).";
  smooth.append(chartSvg({ title: "Smoothness over time", testid: "report-smooth",
    series: [{ x: shown.x, y: shown.smooth, color: "#6a3d9a" }] }), smoothCaption);
  if (shown.smooth.some(Number.isFinite)) r.appendChild(smooth);  // no therapy repetition yet: no chart
  h("h2", "Sessions");
  const table = document.createElement("table");
  table.className = "table";
  table.dataset.testid = "report-table";
  const head = tableRow(["Date", "Ankle", "Length", "Therapist", "Exercise", "Best reached (+ / −)", "Outcome", "Pain before → after", "Notes"]);
  head.querySelectorAll("td").forEach((td) => { const th = document.createElement("th"); th.textContent = td.textContent; td.replaceWith(th); });
  const thead = document.createElement("thead"); thead.appendChild(head);
  const tbody = document.createElement("tbody");
  for (const s of sessions) {
    const d = details.get(s.id);
    const found = (sign) => (assessedDeg(s, sign) === null ? "—" : `${assessedDeg(s, sign).toFixed(1)}°`);
    const reached = isAssessment(s) ? `${found(1)} / ${found(-1)} (assessed)` : d?.repetitions.length
      ? `${Math.max(...d.repetitions.map((x) => x.rom_positive_deg)).toFixed(1)}° / ${Math.max(...d.repetitions.map((x) => x.rom_negative_deg)).toFixed(1)}°`
      : "—";
    tbody.appendChild(tableRow([dateTime(sessionDate(s)), sideShort(s.side), s.started_at ? duration(lengthOf(s)) : "—", s.started_by || "—",
      exerciseWords(s), reached, outcomeWords(s), painText(s), s.notes || ""]));
  }
  table.append(thead, tbody);
  r.appendChild(table);
  h("p", `${sessions.length} session${sessions.length === 1 ? "" : "s"}. Angles are the largest reached in the session's repetitions; ` +
    "for a range assessment, the angle where the resistance reached its threshold (or the range end).", "hint");
  r.appendChild(signatureBlock());
  r.hidden = false;
  r.dataset.ready = "1";
  return sessions.length;
}

$("#btn-print").addEventListener("click", async () => {
  if (!state.patient) {  // a report is one patient's
    $("#history-message").textContent = "Choose a patient on the Patients tab first: the report is of one patient.";
    return;
  }
  await prepareReport();
  window.print();
});

export function initHistory() {
  initFhirExport();
  initGoals(() => loadHistory());
  for (const sel of ["#history-notes [name=pain_before]", "#history-notes [name=pain_after]"]) fillPain($(sel));
  $("#btn-audit-csv").addEventListener("click", () =>
    download("/audit.csv", "audit.csv").catch((e) => banner("info", "csv", "No CSV", errorWords(e))));
}

/// The audit log, for admins only (the card stays hidden for others).
export async function loadAudit() {
  const card = $("#audit-card");
  card.hidden = auth.role !== "admin";
  if (card.hidden) return;
  const entries = await get("/audit?limit=50");
  const rows = $("#audit-rows");
  rows.replaceChildren();
  for (const e of entries)
    rows.appendChild(tableRow([dateTime(e.at), e.username || "—", e.address, e.action.replace("/api/v1", ""), e.target, e.outcome]));
}
