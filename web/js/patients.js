// The Patients tab: the list (search, sort, each patient's last session), creating a patient
// and editing a patient's limits. Choosing a patient fills the plan's defaults from the
// patient's limits and opens the Plan tab.
import { auth, get, isTherapist, patch, post } from "./api.js";
import { initLimitHistory, showLimitHistory } from "./limithistory.js";
import { applyDefaults } from "./plan.js";
import { loadNormalRanges, showNormalForm } from "./goals.js";
import { defaultSides, sideWords } from "./sides.js";
import { $, confirmDialog, state } from "./ui.js";
import { ROM_NAMES, cap, dateTime, limitChanges, num, outcomeWords, raiseQuestion } from "./words.js";
import { errorWords } from "./errors.js";
import { clinicNotes, fromRobotTag } from "./clinic_patients.js";

let onChosen = () => {};

export async function loadPatients() {
  const [patients, sessions] = await Promise.all([get("/patients"), get("/sessions")]);
  state.patients = patients;
  state.lastSession = new Map();
  for (const s of sessions) if (!state.lastSession.has(s.patient_id)) state.lastSession.set(s.patient_id, s);  // newest first
  if (state.patient) state.patient = patients.find((p) => p.id === state.patient.id) || null;
  renderPatients();
  await loadNormalRanges();
  showNormalForm();
}

export function renderPatients() {
  const q = $("#patient-search").value.trim().toLowerCase();
  const sort = $("#patient-sort").value;
  const last = (p) => state.lastSession.get(p.id);
  const list = state.patients
    .filter((p) => !q || p.pseudonym.toLowerCase().includes(q) || (p.display_name || "").toLowerCase().includes(q))
    .sort((a, b) => sort === "code" ? a.pseudonym.localeCompare(b.pseudonym)
      : sort === "name" ? (a.display_name || a.pseudonym).localeCompare(b.display_name || b.pseudonym)
        : ((last(b)?.started_at ?? last(b)?.created_at ?? 0) - (last(a)?.started_at ?? last(a)?.created_at ?? 0)) || b.id - a.id);
  const ul = $("#patient-list");
  ul.replaceChildren();
  for (const p of list) {
    const li = document.createElement("li");
    li.className = "patient-row";
    li.dataset.pseudonym = p.pseudonym;
    const b = document.createElement("button");
    b.type = "button";
    b.className = "patient-pick";
    b.classList.toggle("selected", state.patient?.id === p.id);
    const title = document.createElement("strong");
    title.textContent = p.display_name ? `${p.pseudonym} · ${p.display_name}` : p.pseudonym;
    const from = fromRobotTag(p);
    if (from) title.append(" ", from);
    const sub = document.createElement("span");
    sub.className = "hint";
    const s = last(p);
    sub.textContent = s ? `Last session ${dateTime(s.started_at ?? s.created_at)}: ${outcomeWords(s)}` : "No session yet";
    b.append(title, sub);
    b.addEventListener("click", () => choosePatient(p));
    li.appendChild(b);
    if (isTherapist()) {
      const edit = document.createElement("button");
      edit.type = "button"; edit.className = "btn"; edit.textContent = "Edit limits"; edit.dataset.testid = "edit-patient";
      edit.addEventListener("click", () => editPatient(p));
      li.appendChild(edit);
    }
    const history = document.createElement("button");
    history.type = "button"; history.className = "btn"; history.textContent = "Limit history"; history.dataset.testid = "limit-history";
    history.addEventListener("click", () => showLimitHistory(p).catch((e) => {
      $("#limit-history-error").hidden = false;
      $("#limit-history-error").textContent = `The history could not be read: ${errorWords(e)}`;
    }));
    li.appendChild(history);
    li.append(...clinicNotes(p, (changed) => loadPatients().then(() => patientUpdated(
      state.patients.find((x) => x.id === changed.id) || changed))));
    ul.appendChild(li);
  }
  if (!list.length) {
    const li = document.createElement("li");
    li.className = "hint";
    li.textContent = q ? "No patient matches the search." : "No patient yet: create one.";
    ul.appendChild(li);
  }
}

export function patientLabel(p) {
  const rom = p.rom_limits_deg;
  return `Patient ${p.pseudonym}${p.display_name ? ` (${p.display_name})` : ""} · ${sideWords(p.affected_side)}: plantarflexion ${num(rom.plantarflexion)}°, ` +
    `dorsiflexion ${num(rom.dorsiflexion)}°, inversion ${num(rom.inversion)}°, eversion ${num(rom.eversion)}° · force up to ${num(p.force_limit_n, 0)} N`;
}

/// The patient a user chose last, kept per user on this tablet: a reload or the same user's
/// next login finds it again; another user starts without it.
const rememberKey = () => `ankle.patient.${auth.user}`;
export function restoreChosenPatient() {
  const id = Number(localStorage.getItem(rememberKey()));
  const p = id ? state.patients.find((x) => x.id === id) : null;
  state.patient = p || null;
  $("#current-patient").textContent = p ? patientLabel(p) : "";
  if (p) applyDefaults();
  defaultSides(p);
}
export function forgetChosenPatient() {
  state.patient = null;
  $("#current-patient").textContent = "";
}

function choosePatient(p) {
  state.patient = p;
  if (auth.user) localStorage.setItem(rememberKey(), String(p.id));
  $("#current-patient").textContent = patientLabel(p);
  applyDefaults();
  defaultSides(p);
  renderPatients();
  onChosen();
}

/// A patient changed elsewhere (new limits from an assessment): every view takes the new record.
export function patientUpdated(p) {
  state.patients = state.patients.map((x) => (x.id === p.id ? p : x));
  if (state.patient?.id === p.id) {
    state.patient = p;
    $("#current-patient").textContent = patientLabel(p);
  }
  if (state.run?.patient?.id === p.id) state.run.patient = p;
  renderPatients();
  document.dispatchEvent(new CustomEvent("ankle:patient-changed", { detail: p }));  // the Run tab re-checks its plan
}

let editing = null;
function editPatient(p) {
  editing = p;
  const f = $("#patient-form");
  f.elements.pseudonym.value = p.pseudonym;
  f.elements.pseudonym.readOnly = true;
  f.elements.display_name.value = p.display_name || "";
  f.elements.affected_side.value = p.affected_side || "unknown";
  for (const n of ROM_NAMES) f.elements[n].value = String(p.rom_limits_deg[n]);
  f.elements.force_limit_n.value = String(p.force_limit_n);
  $("#patient-form-title").textContent = `Edit patient ${p.pseudonym}`;
  $("#patient-submit").textContent = "Save limits";
  $("#patient-cancel").hidden = false;
  $("#patient-error").hidden = true;
  f.scrollIntoView({ block: "nearest" });
}
function endEdit() {
  editing = null;
  const f = $("#patient-form");
  f.reset();
  f.elements.pseudonym.readOnly = false;
  $("#patient-form-title").textContent = "New patient";
  $("#patient-submit").textContent = "Create patient";
  $("#patient-cancel").hidden = true;
}

/// `chosen`: called once a patient is chosen (the app opens the Plan tab).
export function initPatients(chosen) {
  onChosen = chosen;
  initLimitHistory((p) => patientUpdated(p));
  $("#patient-search").addEventListener("input", renderPatients);
  $("#patient-sort").addEventListener("change", renderPatients);
  $("#patient-cancel").addEventListener("click", endEdit);
  $("#patient-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const f = new FormData(ev.target);
    const err = $("#patient-error");
    const body = { display_name: f.get("display_name").trim(), affected_side: f.get("affected_side"), rom_limits_deg: {} };
    if (!editing) body.pseudonym = f.get("pseudonym").trim();
    if (!editing && !body.pseudonym) { err.hidden = false; err.textContent = "Enter a patient code."; return; }
    const device = state.limits?.rom_limits_deg || {};
    for (const n of ROM_NAMES) {
      const raw = String(f.get(n)).trim();
      if (raw === "") continue;
      const v = Number(raw);
      if (!Number.isFinite(v) || v < 0 || (device[n] !== undefined && v > device[n])) {
        err.hidden = false;
        err.textContent = `${cap(n)} must be 0 to ${num(device[n])}° (the device's limit).`;
        return;
      }
      body.rom_limits_deg[n] = v;
    }
    const force = String(f.get("force_limit_n")).trim();
    if (force !== "") body.force_limit_n = Number(force);
    if (editing) {  // a raise above the limits before is confirmed by name
      const { changes, raises } = limitChanges(editing, body);
      if (raises.length) {
        const [title, text, ok] = raiseQuestion(editing.pseudonym, raises, changes.filter((c) => !raises.includes(c)));
        if (!(await confirmDialog(title, text, ok))) return;
        body.confirm_raise = true;
      }
    }
    try {
      const p = editing ? await patch(`/patients/${editing.id}`, body) : await post("/patients", body);
      err.hidden = true;
      endEdit();
      await loadPatients();
      choosePatient(state.patients.find((x) => x.id === p.id) || p);
      patientUpdated(state.patients.find((x) => x.id === p.id) || p);
    } catch (e) {
      err.hidden = false;
      err.textContent = errorWords(e);
    }
  });
}
