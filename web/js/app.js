// The therapist's tablet UI (SPEC §9): log in, choose or create a patient, build a plan with
// a live preview, run it with the emergency stop always in reach, watch it live, read safety
// banners and reset, and review the history. Talks to ankled's REST API and WebSocket only.
import { ApiError, auth, download, get, post } from "./api.js";
import { LiveChart, makeChart } from "./charts.js";
import { Live } from "./live.js";
import { Mechanism } from "./mechanism.js";

const $ = (sel) => document.querySelector(sel);
const ROM_NAMES = ["plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"];
const AXIS = { plantarflexion_dorsiflexion: 0, inversion_eversion: 1, adduction_abduction: 2 };
const ROM_OF = {  // positive and negative direction of each motion
  plantarflexion_dorsiflexion: ["plantarflexion", "dorsiflexion"],
  inversion_eversion: ["inversion", "eversion"],
  adduction_abduction: ["adduction", "abduction"],
};

const mean = (values) => (values.length ? values.reduce((a, b) => a + b, 0) / values.length : null);
const meanText = (values) => (values.length ? mean(values).toFixed(2) : "—");

/// A table row of text cells.
function tableRow(values) {
  const tr = document.createElement("tr");
  for (const v of values) {
    const td = document.createElement("td");
    td.textContent = v;
    tr.appendChild(td);
  }
  return tr;
}

function setProgress(cycle, cycles, elapsedS) {
  $("#progress-text").textContent =
    `cycle ${cycle} of ${cycles}` + (elapsedS === undefined ? "" : ` · ${elapsedS.toFixed(0)} s`);
  $("#progress-bar").style.width = `${Math.min(100, (100 * cycle) / Math.max(1, cycles))}%`;
}

// What happened and what to do next, per hazard (safety/README.md).
const HAZARD_HELP = {
  estop: ["Emergency stop pressed on a tablet", "Check the patient. When safe, press Reset & home."],
  stop_button: ["The stop button on the device was pressed", "Release the button, check the patient, then Reset & home."],
  strap_opened: ["The foot strap is open", "Close the strap around the foot, then Reset & home."],
  force_over_limit: ["A leg force went over the limit", "Check the patient for pain or spasm. Lower the amplitude or speed before trying again."],
  force_fluctuation: ["The leg forces fluctuated strongly", "Check that the foot is strapped firmly and the patient is relaxed."],
  load_reversal: ["The patient pushed against the motion", "The robot went back to neutral. Ask the patient, then resume or stop."],
  rom_exceeded: ["The ankle left its allowed range", "Check the patient's range limits and the plan."],
  stroke_exceeded: ["An actuator reached the end of its stroke", "Call service if this repeats."],
  speed_exceeded: ["The motion was faster than allowed", "Lower the speed of the plan."],
  acceleration_exceeded: ["The motion accelerated more than allowed", "Use a longer ramp."],
  tracking_error: ["An actuator did not follow its command", "Check for an obstruction, then Reset & home."],
  drive_fault: ["A drive reported a fault", "Reset & home; call service if it repeats."],
  emcy: ["A drive sent an emergency message", "Reset & home; call service if it repeats."],
  heartbeat_loss: ["A drive stopped answering", "Check the cables and power of the drives."],
  node_reboot: ["A drive restarted", "Reset & home."],
  bus_off: ["The CAN bus failed", "Check the CAN cable and termination."],
  deadman: ["The controlling tablet went quiet", "Keep this page open while a session runs, then resume."],
  restart: ["The robot restarted", "Reset & home before the next session."],
  feedback_timeout: ["The drives' feedback stopped arriving", "Check the CAN connection, then Reset & home."],
  load_cell_stuck: ["A load cell stopped changing", "Call service: the force sensor may be faulty."],
  encoder_jump: ["A position reading jumped", "Call service: the encoder may be faulty."],
};

const state = {
  patients: [], patient: null, plan: null, sessionId: null, sessionState: null, device: null,
  cycles: 0, link: "offline", history: [],
};

// ---------------------------------------------------------------- views and tabs
function showView(name) {
  $("#login-view").hidden = name !== "login";
  $("#app-view").hidden = name !== "app";
  $("#logout").hidden = name !== "app";
  $("#who").textContent = name === "app" ? `${auth.user} (${auth.role})` : "";
}

function showTab(name) {
  for (const b of document.querySelectorAll(".tab")) b.setAttribute("aria-selected", String(b.dataset.tab === name));
  for (const p of document.querySelectorAll(".tab-panel")) p.hidden = p.id !== `tab-${name}`;
  if (name === "plan") {
    schedulePreview();
    loadSavedPlans().catch(() => {});
  }
  if (name === "history") {
    loadHistory();
    loadAudit().catch(() => {});
  }
}

function showError(el, err) {
  el.hidden = !err;
  el.textContent = err ? (err.field ? `${err.field}: ${err.message}` : err.message) : "";
}

// ---------------------------------------------------------------- login
$("#login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  try {
    const r = await post("/auth/login", { username: $("#login-user").value, password: $("#login-pass").value });
    auth.set(r.token, r.role, $("#login-user").value);
    showError($("#login-error"), null);
    await enterApp();
  } catch (e) {
    showError($("#login-error"), e.status === 401 ? { message: "Wrong user name or password" } : e);
  }
});

$("#logout").addEventListener("click", async () => {
  try { await post("/auth/logout"); } catch { /* the token may already be gone */ }
  auth.clear();
  live.stop();
  showView("login");
});

// ---------------------------------------------------------------- patients
async function loadPatients() {
  state.patients = await get("/patients");
  const list = $("#patient-list");
  list.replaceChildren();
  for (const p of state.patients) {
    const li = document.createElement("li");
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = p.display_name ? `${p.pseudonym} · ${p.display_name}` : p.pseudonym;
    b.classList.toggle("selected", state.patient?.id === p.id);
    b.addEventListener("click", () => choosePatient(p));
    li.appendChild(b);
    list.appendChild(li);
  }
}

function choosePatient(p) {
  state.patient = p;
  const rom = p.rom_limits_deg;
  $("#current-patient").textContent =
    `Patient ${p.pseudonym}: PF ${rom.plantarflexion}° DF ${rom.dorsiflexion}° · force ≤ ${p.force_limit_n} N`;
  loadPatients();
  showTab("plan");
}

$("#patient-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = new FormData(ev.target);
  const body = { pseudonym: f.get("pseudonym").trim(), display_name: f.get("display_name").trim(), rom_limits_deg: {} };
  for (const n of ROM_NAMES) if (f.get(n) !== "") body.rom_limits_deg[n] = Number(f.get(n));
  if (f.get("force_limit_n") !== "") body.force_limit_n = Number(f.get("force_limit_n"));
  try {
    const p = await post("/patients", body);
    ev.target.reset();
    showError($("#patient-error"), null);
    await loadPatients();
    choosePatient(p);
  } catch (e) {
    showError($("#patient-error"), e);
  }
});

// ---------------------------------------------------------------- plan and preview
function planFromForm() {
  const f = new FormData($("#plan-form"));
  const plan = { motion: f.get("motion"), profile: f.get("profile") };
  for (const k of ["amplitude_deg", "amplitude_neg_deg", "omega_max_deg_s", "ramp_s", "hold_s"]) plan[k] = Number(f.get(k));
  for (const k of ["cycles", "warmup_cycles"]) plan[k] = Math.round(Number(f.get(k)));
  return plan;
}

let previewChart = null, previewLimits = [], previewTimer = null, previewSeq = 0;
let savedPlans = [];
async function loadSavedPlans() {
  const select = $("#saved-plans");
  select.replaceChildren(new Option("— build a new plan —", ""));
  savedPlans = state.patient ? await get(`/patients/${state.patient.id}/plans`) : [];
  savedPlans.forEach((p, i) => {
    const q = p.plan;
    const when = new Date(p.created_at * 1000).toISOString().slice(0, 16).replace("T", " ");
    select.appendChild(new Option(`${when} · ${q.profile} ${q.amplitude_deg}° @ ${q.omega_max_deg_s}°/s × ${q.cycles}`, String(i)));
  });
}

$("#saved-plans").addEventListener("change", (ev) => {
  const saved = savedPlans[Number(ev.target.value)];
  if (!saved || ev.target.value === "") return;
  const form = $("#plan-form");
  for (const [k, v] of Object.entries(saved.plan)) {
    const field = form.elements.namedItem(k);
    if (field) field.value = String(v);
  }
  schedulePreview();
});

$("#save-plan").addEventListener("click", async () => {
  if (!state.patient) return;
  try {
    await post(`/patients/${state.patient.id}/plans`, { plan: planFromForm() });
    await loadSavedPlans();
    $("#saved-plans").value = "0";  // newest first
  } catch (e) {
    renderViolations(e.violations || [], e.violations ? null : e);
  }
});

function schedulePreview() {
  clearTimeout(previewTimer);
  previewTimer = setTimeout(runPreview, 250);
}
$("#plan-form").addEventListener("input", schedulePreview);

async function runPreview() {
  if ($("#tab-plan").hidden) return;
  const plan = planFromForm();
  const seq = ++previewSeq;
  $("#preview-state").textContent = "updating…";
  try {
    const body = { ...plan };
    if (state.patient) body.patient_id = state.patient.id;
    const r = await post("/plans/preview", body);
    if (seq !== previewSeq) return;  // a newer preview is on its way
    state.plan = plan;
    renderPreview(r, plan);
    $("#preview-state").textContent = `${r.duration_s.toFixed(1)} s`;
  } catch (e) {
    if (seq !== previewSeq) return;
    state.plan = null;
    $("#preview-state").textContent = "";
    renderViolations([], e);
  }
}

function renderPreview(r, plan) {
  if (!previewChart)
    previewChart = makeChart($("#preview-chart"), {
      yLabel: "° and °/s",
      series: [{ label: "angle (°)" }, { label: "speed (°/s)", color: "#17733a" }],
      limits: () => previewLimits,
    });
  const [pos, neg] = ROM_OF[plan.motion];
  const rom = state.patient ? state.patient.rom_limits_deg : null;
  previewLimits = rom ? [
    { value: rom[pos], label: `${pos} limit ${rom[pos]}°` },
    { value: -rom[neg], label: `${neg} limit ${rom[neg]}°` },
  ] : [];
  previewChart.setData([r.samples.t_s, r.samples.angle_deg, r.samples.omega_deg_s]);
  const m = r.metrics;
  const rows = [
    ["Duration", `${r.duration_s.toFixed(1)} s`],
    ["Constant-speed fraction", `${(m.constant_speed_fraction * 100).toFixed(1)} %`],
    ["Peak acceleration", `${m.peak_accel_deg_s2.toFixed(1)} °/s²`],
    ["Peak jerk", `${m.peak_jerk_deg_s3.toFixed(1)} °/s³`],
    ["Fluctuations", String(m.fluctuations)],
    ["SPARC", meanText(m.sparc)],
    ["Largest actuator stroke", `${Math.max(...r.samples.displacement_mm.flat().map(Math.abs)).toFixed(1)} mm`],
  ];
  const dl = $("#preview-metrics");
  dl.replaceChildren();
  for (const [k, v] of rows) {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = v;
    dl.append(dt, dd);
  }
  renderViolations(r.violations);
}

function renderViolations(violations, error) {
  const ul = $("#preview-violations");
  ul.replaceChildren();
  ul.classList.toggle("none", !error && violations.length === 0);
  if (error) {
    const li = document.createElement("li");
    li.textContent = error.field ? `${error.field}: ${error.message}` : error.message;
    ul.appendChild(li);
  } else if (violations.length === 0) {
    const li = document.createElement("li");
    li.textContent = "Within every limit";
    ul.appendChild(li);
  }
  for (const v of violations) {
    const li = document.createElement("li");
    li.textContent = `${v.limit}: ${v.value.toFixed(1)} over the limit ${v.max.toFixed(1)} at ${v.t_s.toFixed(1)} s`;
    ul.appendChild(li);
  }
  $("#create-session").disabled = !!error || violations.length > 0 || !state.patient;
  $("#save-plan").disabled = $("#create-session").disabled;
}

$("#create-session").addEventListener("click", async () => {
  if (!state.patient) return;
  // What the form says now (the server checks it again), not the last preview's plan.
  state.plan = planFromForm();
  try {
    const s = await post("/sessions", { patient_id: state.patient.id, plan: state.plan });
    state.sessionId = s.id;
    state.sessionState = s.state;
    state.cycles = s.plan.cycles;
    repsBody.replaceChildren();
    live.takeControl();  // this tablet's keep-alives now feed the dead-man
    showTab("run");
    renderRun();
  } catch (e) {
    renderViolations(e.violations || [], e.violations ? null : e);
  }
});

// ---------------------------------------------------------------- run
const repsBody = $("#live-reps tbody");
async function sessionAction(action) {
  try {
    await post(`/sessions/${state.sessionId}/${action}`);
  } catch (e) {
    banner("info", "The robot did not do that", e.message);
  }
}
$("#btn-start").addEventListener("click", () => sessionAction("start"));
$("#btn-pause").addEventListener("click", () => sessionAction("pause"));
$("#btn-resume").addEventListener("click", () => sessionAction("resume"));
$("#btn-stop").addEventListener("click", () => sessionAction("stop"));
$("#btn-home").addEventListener("click", async () => {
  try {
    if (state.device?.latched) await post("/device/reset");
    await post("/device/home");
    clearBanners();
  } catch (e) {
    banner("info", "Not reset", e.message);
  }
});
$("#estop").addEventListener("click", () => {
  // Never waits for anything else; the server latches it in the next control cycle.
  post("/device/estop").catch((e) => banner("alarm", "The emergency stop did not reach the robot", `${e.message}. Use the stop button on the device.`));
});

function renderRun() {
  const s = state.sessionState;
  const dev = state.device?.state;
  const therapist = auth.role !== "observer";
  $("#session-label").textContent = state.sessionId ? `Session ${state.sessionId}: ${s}` : "No session";
  $("#btn-start").disabled = !therapist || !state.sessionId || s !== "created" || dev !== "ready";
  $("#btn-pause").disabled = !therapist || s !== "running";
  $("#btn-resume").disabled = !therapist || s !== "paused";
  $("#btn-stop").disabled = !therapist || !(s === "running" || s === "paused");
  $("#btn-home").disabled = !therapist || !(dev === "idle" || dev === "aborted" || dev === "completed" || dev === "stopped");
}

function onSessionEvent(e) {
  if (e.id !== state.sessionId) return;
  if (e.event === "state") {
    state.sessionState = e.state;
    setProgress(e.progress.cycle, e.progress.cycles, e.progress.elapsed_s);
  } else if (e.event === "repetition") {
    const r = e.repetition;
    repsBody.appendChild(tableRow([r.index + 1, r.rom_positive_deg.toFixed(1), r.rom_negative_deg.toFixed(1),
      r.peak_force_n.toFixed(0), meanText(r.sparc)]));
    setProgress(r.index + 1, state.cycles);
  }
  renderRun();
}

// ---------------------------------------------------------------- live
let charts = null, mechanism = null;
function setupLive() {
  const axis = () => AXIS[state.plan?.motion ?? "plantarflexion_dorsiflexion"];
  const romLimits = () => {
    if (!state.patient) return [];
    const [pos, neg] = ROM_OF[state.plan?.motion ?? "plantarflexion_dorsiflexion"];
    const rom = state.patient.rom_limits_deg;
    return [{ value: rom[pos], label: `${pos} ${rom[pos]}°` }, { value: -rom[neg], label: `${neg} ${rom[neg]}°` }];
  };
  charts = {
    angle: new LiveChart($("#chart-angle"), { yLabel: "°", series: [{ label: "planned", dash: [6, 4] }, { label: "measured", color: "#b3001b" }], limits: romLimits }),
    speed: new LiveChart($("#chart-speed"), { yLabel: "°/s", series: [{ label: "planned", dash: [6, 4] }, { label: "measured", color: "#b3001b" }] }),
    disp: new LiveChart($("#chart-disp"), { yLabel: "mm", series: [{ label: "leg 1" }, { label: "leg 2" }, { label: "leg 3" }] }),
    force: new LiveChart($("#chart-force"), {
      yLabel: "N", series: [{ label: "leg 1" }, { label: "leg 2" }, { label: "leg 3" }],
      limits: () => (state.patient ? [{ value: state.patient.force_limit_n, label: `limit ${state.patient.force_limit_n} N` },
        { value: -state.patient.force_limit_n, label: "" }] : []),
    }),
  };
  charts.axis = axis;
  mechanism = new Mechanism($("#mechanism"));
}

function onTelemetry(t) {
  const a = charts.axis();
  charts.angle.push(t.t_s, [t.planned_pose_deg[a], t.measured_pose_deg[a]]);
  charts.speed.push(t.t_s, [t.planned_rate_deg_s[a], t.measured_rate_deg_s[a]]);
  charts.disp.push(t.t_s, t.displacement_mm);
  charts.force.push(t.t_s, t.force_n);
  mechanism.update({ angleDeg: t.measured_pose_deg[a], displacementMm: t.displacement_mm, forceN: t.force_n, strapClosed: t.strap_closed });
  $("#mechanism").dataset.frames = String((Number($("#mechanism").dataset.frames) || 0) + 1);
  const changed = state.device?.state !== t.state || state.device?.latched !== t.latched;
  state.device = { ...(state.device || {}), state: t.state, latched: t.latched, faults: t.faults, strap_closed: t.strap_closed };
  if (changed) renderDevice();
}

function renderDevice() {
  const d = state.device;
  if (!d) return;
  const chip = $("#device-state");
  chip.textContent = d.latched ? `FAULT: ${d.faults.join(", ") || d.state}` : d.state;
  chip.classList.toggle("chip-fault", !!d.latched);
  $("#strap").textContent = d.strap_closed ? "strap closed" : "strap open";
  if (d.drives) {
    const ul = $("#drives");
    ul.replaceChildren();
    for (const dr of d.drives) {
      const li = document.createElement("li");
      li.textContent = `drive ${dr.node}: ${dr.state.replaceAll("_", " ")}`;
      ul.appendChild(li);
    }
  }
  if (!d.latched) clearBanners("alarm");
  for (const f of d.faults || []) showHazard(f);
  renderRun();
}

function onLink(link) {
  state.link = link;
  const chip = $("#conn");
  chip.textContent = link === "live" ? "live" : link === "stale" ? "stale data" : link === "unauthorized" ? "logged out" : "offline";
  chip.className = `chip chip-${link === "live" ? "live" : link === "stale" ? "stale" : "offline"}`;
  for (const f of document.querySelectorAll("[data-live]")) {
    f.textContent = link === "live" ? "LIVE" : "NOT LIVE";
    f.className = `live-flag ${link === "live" ? "live" : "stale"}`;
  }
  if (charts) for (const k of ["angle", "speed", "disp", "force"]) charts[k].setStale(link !== "live");
  if (link === "unauthorized") { auth.clear(); showView("login"); }
  if (link === "live") clearBanners("link");
  else if (link === "offline" && auth.token) banner("link", "No connection to the robot", "Reconnecting… The plots are not live until it is back.");
}

async function onSnapshot(snapshot) {
  state.device = snapshot;
  renderDevice();
  // After a reconnect (perhaps a daemon restart) the session's state is read again.
  if (state.sessionId) {
    try {
      const s = await get(`/sessions/${state.sessionId}`);
      state.sessionState = s.state;
      renderRun();
    } catch { /* shown by the next action */ }
  }
}

// ---------------------------------------------------------------- banners
function banner(kind, title, text) {
  const id = `banner-${kind}-${title}`;
  if (document.getElementById(id)) return;
  const div = document.createElement("div");
  div.id = id;
  div.className = `banner ${kind === "alarm" ? "" : "info"}`;
  div.dataset.kind = kind;
  div.dataset.testid = "safety-banner";
  const body = document.createElement("div");
  const strong = document.createElement("strong"); strong.textContent = title;
  const p = document.createElement("span"); p.textContent = text;
  body.append(strong, p);
  div.appendChild(body);
  if (kind === "alarm" && auth.role !== "observer") {
    const b = document.createElement("button");
    b.className = "btn btn-primary"; b.textContent = "Reset & home"; b.dataset.testid = "banner-reset";
    b.addEventListener("click", () => $("#btn-home").click());
    div.appendChild(b);
  } else {
    const b = document.createElement("button");
    b.className = "btn"; b.textContent = "Dismiss";
    b.addEventListener("click", () => div.remove());
    div.appendChild(b);
  }
  $("#banners").appendChild(div);
}

function clearBanners(kind) {
  for (const b of [...$("#banners").children]) if (!kind || b.dataset.kind === kind) b.remove();
}

function showHazard(kind, event) {
  const [what, todo] = HAZARD_HELP[kind] || [`Safety stop: ${kind.replaceAll("_", " ")}`, "Check the patient, then Reset & home."];
  let detail = todo;
  if (event && Number.isFinite(event.value) && event.unit)
    detail = `${event.value.toFixed(1)} ${event.unit} (limit ${event.limit.toFixed(1)} ${event.unit}). ${todo}`;
  banner("alarm", what, detail);
}

function onSafety(e) {
  if (e.warning) {  // e.g. the recording could not be saved: control goes on
    banner("info", "Recording incomplete", e.message || e.kind);
    return;
  }
  if (e.action === "pause" || e.action === "reverse_to_neutral") {
    const [what, todo] = HAZARD_HELP[e.kind] || [e.kind, ""];
    banner("info", what, todo);
  } else {
    showHazard(e.kind, e);
  }
}

// ---------------------------------------------------------------- history
let progressChart = null;
async function loadHistory() {
  if (!state.patient) return;
  const sessions = await get(`/sessions?patient_id=${state.patient.id}`);
  const rows = $("#history-rows");
  rows.replaceChildren();
  const done = [];
  for (const s of sessions) {
    const plan = s.plan;
    const tr = tableRow([s.id, s.state, `${s.progress.cycle}/${s.progress.cycles}`,
      `${plan.profile} ${plan.amplitude_deg}° @ ${plan.omega_max_deg_s}°/s`]);
    tr.dataset.session = s.id;
    const td = document.createElement("td");
    const b = document.createElement("button");
    b.className = "btn"; b.textContent = "CSV";
    b.addEventListener("click", (ev) => {
      ev.stopPropagation();
      download(`/sessions/${s.id}/telemetry.csv`, `session-${s.id}.csv`).catch((e) => banner("info", "No CSV", e.message));
    });
    td.appendChild(b);
    tr.appendChild(td);
    tr.addEventListener("click", () => showSession(s.id));
    rows.appendChild(tr);
    if (s.progress.cycle > 0 && done.length < 30) done.push(s.id);
  }
  // The list carries no repetitions: read them for the sessions that have some.
  const details = await Promise.all(done.map((id) => get(`/sessions/${id}`)));
  done.length = 0;
  for (const d of details) if (d.repetitions.length) done.push(d);
  // Progress over sessions, oldest first: the best ROM and the mean SPARC of each session.
  done.reverse();
  const x = done.map((_, i) => i + 1);
  const rom = done.map((s) => Math.max(...s.repetitions.map((r) => r.rom_positive_deg)));
  const sparc = done.map((s) => mean(s.repetitions.flatMap((r) => r.sparc)));
  if (!progressChart)
    progressChart = makeChart($("#chart-progress"), {
      xLabel: "session (oldest first)", yLabel: "ROM (°) / SPARC", xIncrs: [1, 2, 5, 10, 20],
      series: [{ label: "best ROM + (°)", points: true }, { label: "mean SPARC", color: "#6a3d9a", points: true }],
    });
  progressChart.setData([x, rom, sparc]);
  $("#chart-progress").dataset.sessions = String(done.length);
}

async function loadAudit() {
  const card = $("#audit-card");
  card.hidden = auth.role !== "admin";
  if (card.hidden) return;
  const entries = await get("/audit?limit=50");
  const rows = $("#audit-rows");
  rows.replaceChildren();
  for (const e of entries)
    rows.appendChild(tableRow([new Date(e.at * 1000).toLocaleString(), e.username || "—", e.address,
      e.action.replace("/api/v1", ""), e.target, e.outcome]));
}
$("#btn-audit-csv").addEventListener("click", () =>
  download("/audit.csv", "audit.csv").catch((e) => banner("info", "No CSV", e.message)));

async function showSession(id) {
  const s = await get(`/sessions/${id}`);
  for (const tr of $("#history-rows").children) tr.classList.toggle("selected", tr.dataset.session === String(id));
  $("#history-detail-title").textContent = `Session ${id}: ${s.state}, ${s.repetitions.length} repetitions`;
  const body = $("#history-reps");
  body.replaceChildren();
  for (const r of s.repetitions)
    body.appendChild(tableRow([r.index + 1, r.rom_positive_deg.toFixed(1), r.rom_negative_deg.toFixed(1),
      r.peak_force_n.toFixed(0), `${(r.constant_speed_fraction * 100).toFixed(0)} %`, meanText(r.sparc)]));
}

// Drive states are not in the telemetry: read them while the link is up.
setInterval(async () => {
  if (state.link !== "live" || $("#tab-run").hidden) return;
  try {
    state.device = await get("/device");
    renderDevice();
  } catch { /* the link state says why */ }
}, 2000);

// For the browser tests: how many live samples the plots have received.
window.ankleUi = { livePoints: () => (charts ? charts.angle.points : 0) };

// ---------------------------------------------------------------- start
const live = new Live({
  onTelemetry: (t) => onTelemetry(t), onSession: (e) => onSessionEvent(e), onSafety: (e) => onSafety(e),
  onSnapshot: (s) => onSnapshot(s), onLink: (l) => onLink(l), wantControl: () => auth.role !== "observer" && !!state.sessionId,
});

async function enterApp() {
  showView("app");
  if (!charts) setupLive();
  await loadPatients();
  showTab(state.patient ? "plan" : "patients");
  live.start();
}

for (const b of document.querySelectorAll(".tab")) b.addEventListener("click", () => showTab(b.dataset.tab));
renderRun();
if (auth.token) {
  enterApp().catch((e) => {
    if (e instanceof ApiError && e.status === 401) { auth.clear(); showView("login"); }
  });
} else {
  showView("login");
}
