// A patient's place in the clinic on the Patients tab (docs/clinic.md, "Patients across
// robots"): the robot that registered them, a raise of their limits the clinic holds for a
// therapist here (the clinic's limits against the current ones), and a patient of the same
// pseudonym on another robot who may be the same person. The confirmations are a therapist's:
// an observer sees the buttons disabled, with why.
import { get, isTherapist, post } from "./api.js";
import { confirmDialog } from "./ui.js";
import { ROM_NAMES, num } from "./words.js";
import { errorWords } from "./errors.js";

const THERAPIST_ONLY = "Only a therapist may confirm this.";

/// "from robot ward-b", beside the pseudonym; null for a patient registered here.
export function fromRobotTag(p) {
  const robot = p.clinic?.from_robot;
  if (!robot) return null;
  const tag = document.createElement("span");
  tag.className = "clinic-from";
  tag.dataset.testid = "from-robot";
  tag.textContent = `from robot ${robot}`;
  return tag;
}

function note(kind, words) {
  const div = document.createElement("div");
  div.className = `clinic-note clinic-${kind}`;
  div.dataset.testid = `clinic-${kind}`;
  const p = document.createElement("p");
  p.textContent = words;
  div.appendChild(p);
  return div;
}

/// A therapist's confirm button; disabled for an observer with the reason beside it.
function confirmButton(label, testid, onClick) {
  const wrap = document.createElement("div");
  wrap.className = "clinic-actions";
  const b = document.createElement("button");
  b.type = "button";
  b.className = "btn btn-primary";
  b.textContent = label;
  b.dataset.testid = testid;
  wrap.appendChild(b);
  if (!isTherapist()) {
    b.disabled = true;
    b.title = THERAPIST_ONLY;
    const why = document.createElement("span");
    why.className = "hint";
    why.dataset.testid = `${testid}-why`;
    why.textContent = THERAPIST_ONLY;
    wrap.appendChild(why);
  } else {
    b.addEventListener("click", () => onClick(b));
  }
  return wrap;
}

function failure(div, e) {
  let err = div.querySelector(".error");
  if (!err) {
    err = document.createElement("p");
    err.className = "error";
    div.appendChild(err);
  }
  err.textContent = errorWords(e);
}

/// The limits the held raise changes, "plantarflexion 15° now → 22° from the clinic".
function raiseLines(p, held) {
  const lines = [];
  for (const n of ROM_NAMES)
    if (held.rom_limits_deg[n] !== p.rom_limits_deg[n])
      lines.push(`${n} ${num(p.rom_limits_deg[n])}° now → ${num(held.rom_limits_deg[n])}° from the clinic`);
  if (held.force_limit_n !== p.force_limit_n)
    lines.push(`force ${num(p.force_limit_n, 0)} N now → ${num(held.force_limit_n, 0)} N from the clinic`);
  return lines;
}

function raiseNote(p, changed) {
  const div = note("raise", "The clinic raises this patient's limits (changed on another robot): loading…");
  get(`/patients/${p.id}/clinic-raise`).then((held) => {
    const lines = raiseLines(p, held);
    div.querySelector("p").textContent = `The clinic raises this patient's limits (changed on another robot): ${lines.join("; ")}.`;
    div.appendChild(confirmButton("Confirm the raise", "confirm-clinic-raise", async (b) => {
      if (!(await confirmDialog(`Raise ${p.pseudonym}'s limits?`, `${lines.join("\n")}\n\nThe clinic's limits become this patient's here.`, "Confirm the raise"))) return;
      b.disabled = true;
      try {
        changed(await post(`/patients/${p.id}/clinic-raise/confirm`));
      } catch (e) {
        b.disabled = false;
        failure(div, e);
      }
    }));
  }).catch((e) => failure(div, e));
  return div;
}

function duplicateNote(p, d, changed) {
  const div = note("duplicate", `Same pseudonym on robot ${d.robot} — confirm they are the same person`);
  div.appendChild(confirmButton("Confirm they are the same person", "confirm-same-person", async (b) => {
    const text = `${p.pseudonym} was registered on robot ${d.robot} too. As one patient, each limit is the stricter of the two; names stay on the robot where they were entered, no session is lost.`;
    if (!(await confirmDialog("The same person?", text, "They are the same person"))) return;
    b.disabled = true;
    try {
      changed(await post(`/patients/${p.id}/clinic-duplicate/confirm`, { other: d.clinic_id }));
    } catch (e) {
      b.disabled = false;
      failure(div, e);
    }
  }));
  return div;
}

/// The notes of the patient's row; `changed(patient)` after a confirmation.
export function clinicNotes(p, changed) {
  const notes = [];
  if (p.clinic?.raise_held) notes.push(raiseNote(p, changed));
  if (p.clinic?.pseudonym_taken) {
    notes.push(note("renamed", `The clinic renamed this patient ${p.clinic.pseudonym_taken}, the pseudonym of another patient on this robot: they stay ${p.pseudonym} here until that patient is renamed.`));
  }
  const confirmed = p.clinic?.same_person_confirmed;
  if (confirmed) {
    notes.push(note("duplicate", `Confirmed as the same person as on robot ${confirmed.robot}: the clinic merges them when it is reached.`));
  } else {
    for (const d of p.clinic?.possible_duplicates ?? []) notes.push(duplicateNote(p, d, changed));
  }
  return notes;
}
