// The clinic view's page (docs/clinic.md, "The clinic view"): the tablet's login rules and
// token keeping (js/api.js's auth, this tab only), then every few seconds every robot's live
// state, today's sessions across robots and the picked patient's progress over all robots
// (js/charts.js, as the tablet's history), from ankle-records' /records/v1; and the picked
// patient's FHIR export built from the central record across robots (a therapist's, as the
// tablet's History tab's).
import { ApiError, auth, saveText } from "/js/api.js";
import { makeChart } from "/js/charts.js";
import { DIRECTIONS, HAZARD_HELP, MOTION_NAME, dateOnly, dateTime, num, painText, stateWords, timeOnly } from "/js/words.js";

const REFRESH_MS = 3000;
const $ = (sel) => document.querySelector(sel);
const el = (tag, props = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
};

async function call(method, path, body) {
  const headers = {};
  if (auth.token) headers.Authorization = `Bearer ${auth.token}`;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const res = await fetch(`/records/v1${path}`, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = (res.headers.get("Content-Type") || "").startsWith("application/json") ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, data);
  return data;
}

const isToday = (unixS) => new Date(unixS * 1000).toDateString() === new Date().toDateString();
const clockOrDate = (unixS) => (isToday(unixS) ? timeOnly(unixS) : dateTime(unixS));
const ACTIVE = new Set(["created", "running", "paused", "stopping"]);

/// "12° / 10°": the range reached each way, as the tablet's history says it.
const rangeWords = (s) => (Number.isFinite(s.rom_positive_deg) ? `${num(s.rom_positive_deg)}° / ${num(s.rom_negative_deg)}°` : "—");
const repetitionWords = (s) => (s.outcome ? `${s.repetitions ?? "—"}` : `${s.cycle ?? 0} of ${s.cycles ?? "?"} so far`);

function robotCard(r) {
  const status = r.online
    ? el("span", { className: "chip chip-ok", textContent: "Online" })
    : el("span", { className: "chip chip-offline", textContent: `Offline since ${clockOrDate(r.offline_since)}` });
  status.dataset.testid = "robot-status";
  const s = r.session;
  let doing;
  if (s && ACTIVE.has(s.state) && r.online)
    doing = `Treating ${s.patient_pseudonym}: ${stateWords(s.state).toLowerCase()}, repetition ${s.cycle ?? 0} of ${s.cycles ?? "?"}`;
  else if (s && ACTIVE.has(s.state))
    doing = `Was treating ${s.patient_pseudonym} when it went offline (repetition ${s.cycle ?? 0} of ${s.cycles ?? "?"})`;
  else doing = r.online ? `Free: ${stateWords(r.state)}` : `Last known: ${stateWords(r.state)}`;
  const last = s && !ACTIVE.has(s.state)
    ? el("div", { className: "hint", textContent: `Last session: ${s.patient_pseudonym}, ${stateWords(s.state).toLowerCase()} at ${clockOrDate(s.state_unix_s)}` })
    : "";
  // As the tablet's chips (js/chips.js): "restart" alone is a robot just started, not a fault.
  const faults = (r.faults || []).filter((f) => f !== "restart");
  const faultLine = faults.length
    ? el("p", { className: "robot-faults", textContent: `Safety stop: ${faults.map((f) => HAZARD_HELP[f]?.[0] || f).join("; ")}` })
    : r.latched
      ? el("p", { className: "robot-faults startup", textContent: "Just started: waiting for Reset & home on the robot" })
      : el("p", { className: "robot-faults none", textContent: "No faults" });
  faultLine.dataset.testid = "robot-faults";
  const card = el("li", { className: "robot" },
    el("div", { className: "robot-name" }, el("span", { textContent: r.device_id }), status),
    el("div", { className: "robot-doing", textContent: doing }), last, faultLine,
    el("div", { className: "hint", textContent: `${r.model || "robot"}, software ${r.software_version || "unknown"}` }));
  card.dataset.device = r.device_id;
  card.dataset.online = String(!!r.online);
  card.dataset.testid = "robot";
  return card;
}

function showRobots(robots) {
  $("#robots").replaceChildren(...robots.map(robotCard));
  $("#robots-empty").hidden = robots.length > 0;
  const online = robots.filter((r) => r.online).length;
  $("#robots-when").textContent = `${online} of ${robots.length} online`;
}

function showToday(sessions) {
  $("#today tbody").replaceChildren(...sessions.map((s) => {
    const row = el("tr", {}, el("td", { textContent: timeOnly(s.started_unix_s) }), el("td", { textContent: s.device_id }),
      el("td", { textContent: s.patient_pseudonym }), el("td", { textContent: stateWords(s.outcome || s.state) }),
      el("td", { textContent: repetitionWords(s) }), el("td", { textContent: rangeWords(s) }));
    row.dataset.device = s.device_id;
    return row;
  }));
  $("#today-empty").hidden = sessions.length > 0;
}

let picked = "";
function showPatients(patients) {
  const pick = $("#patient-pick");
  const known = new Set(patients.map((p) => p.patient_pseudonym));
  if (picked && !known.has(picked)) picked = "";
  pick.replaceChildren(el("option", { value: "", textContent: patients.length ? "— choose —" : "no patient yet" }),
    ...patients.map((p) => el("option", { value: p.patient_pseudonym,
      textContent: `${p.patient_pseudonym} (${p.sessions} session${p.sessions === 1 ? "" : "s"} on ${p.robots} robot${p.robots === 1 ? "" : "s"})` })));
  pick.value = picked;
}

let chart = null;
/// The date axis around the sessions, half a day either side, from the data itself: uPlot
/// gives one point alone an axis of years (a day in milliseconds read as seconds).
function dayPadded(u, lo, hi) {
  const xs = (u.data[0] || []).filter(Number.isFinite);
  return xs.length ? [Math.min(...xs) - 43200, Math.max(...xs) + 43200] : [lo, hi];
}

function showProgress(rows) {
  const motion = rows.at(-1)?.motion || "plantarflexion_dorsiflexion";
  const [pos, neg] = DIRECTIONS[motion] || ["one way", "the other way"];
  const shown = rows.filter((r) => (r.motion || motion) === motion && Number.isFinite(r.rom_positive_deg));
  if (!chart)
    chart = makeChart($("#chart-progress"), { xDate: true, xLabel: "date", yLabel: "°", xRange: dayPadded,
      series: [{ label: `${pos} reached`, points: true, color: "#0b5cad", spanGaps: true },
        { label: `${neg} reached`, points: true, color: "#a35a00", spanGaps: true }] });
  chart.series[1].label = `${pos} reached`;
  chart.series[2].label = `${neg} reached`;
  chart.setData([shown.map((r) => r.started_unix_s), shown.map((r) => r.rom_positive_deg), shown.map((r) => -r.rom_negative_deg)]);
  const robots = new Set(rows.map((r) => r.device_id)).size;
  $("#patient-about").textContent = rows.length
    ? `${rows.length} session${rows.length === 1 ? "" : "s"} on ${robots} robot${robots === 1 ? "" : "s"}, ${dateOnly(rows[0].started_unix_s)} to ${dateOnly(rows.at(-1).started_unix_s)}. ` +
      `The chart shows the ${MOTION_NAME[motion]?.toLowerCase() || motion} sessions (${shown.length}).`
    : "No finished session of this patient yet.";
  $("#progress tbody").replaceChildren(...rows.map((r) => {
    const row = el("tr", {}, el("td", { textContent: dateTime(r.started_unix_s) }), el("td", { textContent: r.device_id }),
      el("td", { textContent: MOTION_NAME[r.motion] || r.motion || "—" }), el("td", { textContent: stateWords(r.outcome) }),
      el("td", { textContent: String(r.repetitions ?? "—") }), el("td", { textContent: rangeWords(r) }),
      el("td", { textContent: Number.isFinite(r.peak_force_n) ? `${num(r.peak_force_n)} N` : "—" }),
      el("td", { textContent: painText(r) }), el("td", { textContent: r.notes || "" }));
    row.dataset.device = r.device_id;
    return row;
  }));
}

/// The export button: a patient picked, and a therapist's or an admin's (as on the tablet).
function showFhirButton() {
  $("#btn-fhir").hidden = !picked || !["therapist", "admin"].includes(auth.role);
}

function clearProgress() {
  chart?.setData([[], [], []]);
  $("#progress tbody").replaceChildren();
  $("#patient-about").textContent = "Pick a patient to see their sessions on every robot.";
}

let timer = null;
async function refresh() {
  clearTimeout(timer);
  if (!auth.token) return;
  try {
    const tz = encodeURIComponent(Intl.DateTimeFormat().resolvedOptions().timeZone || "UTC");
    const [robots, today, patients] = await Promise.all([call("GET", "/clinic/robots"),
      call("GET", `/clinic/sessions?tz=${tz}`), call("GET", "/clinic/patients")]);
    showRobots(robots);
    showToday(today);
    showPatients(patients);
    if (picked) showProgress(await call("GET", `/clinic/patients/${encodeURIComponent(picked)}/progress`));
    $("#conn").className = "chip chip-live";
    $("#conn").textContent = `up to date at ${new Date().toLocaleTimeString()}`;
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return loggedOut("Your login has ended: log in again.");
    $("#conn").className = "chip chip-offline";
    $("#conn").textContent = "records unreachable: retrying";
  }
  timer = setTimeout(refresh, REFRESH_MS);
}

function loggedOut(why = "") {
  clearTimeout(timer);
  auth.clear();
  $("#app-view").hidden = true;
  $("#login-view").hidden = false;
  $("#logout").hidden = true;
  $("#who").textContent = "";
  $("#conn").className = "chip chip-offline";
  $("#conn").textContent = "not logged in";
  $("#login-why").textContent = why;
  $("#login-why").hidden = !why;
}

function loggedIn() {
  $("#login-view").hidden = true;
  $("#app-view").hidden = false;
  $("#logout").hidden = false;
  $("#who").textContent = `${auth.user} (${auth.role})`;
  showFhirButton();
  refresh();
}

$("#login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const error = $("#login-error");
  error.hidden = true;
  try {
    const r = await call("POST", "/auth/login", { username: $("#login-user").value, password: $("#login-pass").value });
    auth.set(r.token, r.role, r.username);
    $("#login-pass").value = "";
    $("#login-why").hidden = true;
    loggedIn();
  } catch (e) {
    error.textContent = e.status === 401 ? "Wrong user name or password." : e.message;
    error.hidden = false;
  }
});
$("#logout").addEventListener("click", async () => {
  try { await call("POST", "/auth/logout", {}); } catch { /* the token ends with the tab anyway */ }
  loggedOut();
});
$("#patient-pick").addEventListener("change", (ev) => {
  picked = ev.target.value;
  if (!picked) clearProgress();
  $("#fhir-said").hidden = true;
  showFhirButton();
  refresh();
});
$("#btn-fhir").addEventListener("click", async () => {
  const who = picked, said = $("#fhir-said"), button = $("#btn-fhir");
  button.disabled = true;
  try {
    const bundle = await call("GET", `/clinic/patients/${encodeURIComponent(who)}/fhir`);
    saveText(bundle, `patient-${who}-fhir.json`, "application/fhir+json");
    said.textContent = `Saved the record of ${who} from every robot for the hospital (FHIR): the patient code only, no name.`;
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) return loggedOut("Your login has ended: log in again.");
    said.textContent = `The record was not exported: ${e.message}`;
  } finally {
    button.disabled = false;
    said.hidden = false;
  }
});

if (auth.token) loggedIn();
else loggedOut();
