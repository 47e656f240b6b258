// The "Strength & games" tab: the mode picker in clinical words (passive goes to the Plan tab)
// and, per active mode, its settings (those of the admittance modes in active_forms.js) with
// what it will do in one line; "Prepare the session"
// makes the session (POST /sessions {active}) and goes to the Run tab. The server checks every
// setting against the patient and answers in words naming the field, shown beside it.
import { $, state } from "./ui.js";
import { errorWords, planReason } from "./errors.js";
import { DIRECTIONS } from "./words.js";
import { MODES, activeWords } from "./active_words.js";
import { loadStrength } from "./active_strength.js";
import { buildModeFieldsets, labelModeFields, modeInput, modeSettings } from "./active_forms.js";

let mode = "isometric";
const form = () => $("#active-form");

/// The isometric target band (N·m) the live gauge shows: the therapist's, kept on this tablet.
export function targetBand() {
  try {
    return JSON.parse(sessionStorage.getItem("ankle.band")) || { low: 10, high: 20 };
  } catch {
    return { low: 10, high: 20 };
  }
}

function numberOf(name) {
  const v = form().elements[name].value;
  return v === "" ? undefined : Number(v);
}

/// The `active` object of POST /sessions the form says now.
export function activeBody() {
  const f = form().elements;
  const a = { mode, motion: f.motion.value, side: f.side.value, torque_limit_nm: numberOf("torque_limit_nm") };
  if (mode !== "isometric" && mode !== "isokinetic") {
    modeSettings(form(), mode, a);
  } else if (mode === "isometric") {
    Object.assign(a, { angle_deg: numberOf("angle_deg"), contractions_per_direction: numberOf("contractions_per_direction"),
      contraction_s: numberOf("contraction_s"), rest_s: numberOf("iso_rest_s"), directions: f.directions.value });
    // More angles after the first: the server checks each (and says which is out of range).
    const then = f.then_angles_deg.value.split(/[\s,;]+/).filter((x) => x !== "").map(Number);
    if (then.length) {
      a.angles_deg = [a.angle_deg ?? 0, ...then];
      delete a.angle_deg;
    }
  } else {
    Object.assign(a, { speed_deg_s: numberOf("speed_deg_s"), positive_deg: numberOf("positive_deg"),
      negative_deg: numberOf("negative_deg"), repetitions: numberOf("repetitions"), rest_s: numberOf("kin_rest_s"),
      positive_stroke: f.positive_stroke.value, negative_stroke: f.negative_stroke.value });
  }
  for (const k of Object.keys(a)) if (a[k] === undefined) delete a[k];
  return a;
}

function render() {
  const [pos, neg] = DIRECTIONS[form().elements.motion.value];
  for (const span of form().querySelectorAll("[data-dir]")) span.textContent = span.dataset.dir === "pos" ? pos : neg;
  for (const b of document.querySelectorAll("#mode-picker [data-mode]")) b.setAttribute("aria-pressed", String(b.dataset.mode === mode));
  $("#active-iso").hidden = mode !== "isometric";
  $("#active-kin").hidden = mode !== "isokinetic";
  for (const set of form().querySelectorAll("fieldset[data-mode]")) set.hidden = set.dataset.mode !== mode;
  labelModeFields(form(), form().elements.motion.value);
  const a = activeBody();
  const filled = mode === "isometric"
    ? { contractions_per_direction: 3, contraction_s: 5, rest_s: 10, directions: "both", angle_deg: 0, ...a }
    : mode === "isokinetic"
      ? { speed_deg_s: 15, positive_deg: 15, negative_deg: 10, repetitions: 3, positive_stroke: "concentric", negative_stroke: "concentric", ...a }
      : a;
  $("#active-summary").textContent = activeWords(filled);
  $("#active-error").hidden = true;
  clearFieldErrors();
}

/// `onUse(active, onError)` makes the session; `onPassive()` goes to the passive plan editor.
export function initActive({ onUse, onPassive }) {
  const picker = $("#mode-picker");
  buildModeFieldsets(form(), $("#active-kin"));
  for (const m of MODES) {
    const b = document.createElement("button");
    b.type = "button";
    b.className = "btn mode-btn";
    b.dataset.mode = m.mode;
    b.setAttribute("data-testid", `mode-${m.mode}`);
    const name = document.createElement("strong");
    name.textContent = m.name;
    const what = document.createElement("span");
    what.className = "hint";
    what.textContent = m.what;
    b.append(name, what);
    b.addEventListener("click", () => {
      if (m.mode === "passive") { onPassive(); return; }
      mode = m.mode;
      render();
    });
    picker.appendChild(b);
  }
  form().addEventListener("input", render);
  form().addEventListener("submit", (ev) => {
    ev.preventDefault();
    if (!state.patient) {
      showError("Choose a patient first (Patients tab).");
      return;
    }
    const f = form().elements;
    sessionStorage.setItem("ankle.band", JSON.stringify({ low: Number(f.band_low_nm.value) || 0, high: Number(f.band_high_nm.value) || 0 }));
    // The exercise's own refusals are written for the tablet ("must lie between 2 and 30 °/s")
    // and read well beside the field's label; the planner's (a guided plan) in the clinic's words.
    const own = (e) => (e.code === "out_of_range" || e.code === "invalid_active") && !planReason(e);
    onUse(activeBody(), (e) => showError(own(e) ? e.message : errorWords(e), e.field));
  });
  render();
}

const clearFieldErrors = () => {
  for (const e of form().querySelectorAll(".field-error")) e.remove();
  for (const e of form().querySelectorAll(".invalid")) e.classList.remove("invalid");
};

function showError(message, field) {
  clearFieldErrors();
  const el = $("#active-error");
  el.hidden = false;
  const input = mode !== "isometric" && mode !== "isokinetic" ? modeInput(form(), mode, field)
    : field && form().querySelector(`[name="${{ rest_s: mode === "isometric" ? "iso_rest_s" : "kin_rest_s", angles_deg: "then_angles_deg" }[field] ?? field}"]`);
  // The field as the form names it, then the server's words: "Speed (°/s): must lie between …".
  const label = input && [...input.closest("label").childNodes].filter((n) => n !== input && n.tagName !== "SELECT")
    .map((n) => n.textContent).join("").trim();
  el.textContent = label ? `${label}: ${message}` : message;
  if (!input) return;
  input.classList.add("invalid");
  // The server's words under the field's row too (the message at the form's foot may be out of
  // view), across the form's grid so that the inputs of the row stay aligned.
  const words = document.createElement("p");
  words.className = "field-error";
  words.setAttribute("role", "alert");
  words.dataset.testid = "field-error";
  words.textContent = message;
  input.closest("label").after(words);
  input.scrollIntoView({ block: "center" });
}

/// The tab shown: the browsed patient's strength so far.
export function activeTabShown() {
  render();
  if (state.patient) loadStrength(state.patient).catch(() => {});
}
