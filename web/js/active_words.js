// The clinical words of active training (docs/training-modes.md): the modes as a therapist
// names them, a program in one line, a phase as the patient is told it, and a result's numbers.
import { DIRECTIONS, cap, num } from "./words.js";

/// The mode picker's entries: the server's mode, what the therapist reads, what it does.
export const MODES = [
  { mode: "passive", name: "Passive", what: "The robot moves the foot through a plan; the patient relaxes." },
  { mode: "isometric", name: "Hold and push", what: "The foot is held still at an angle (or a few in turn); the patient pushes against it, each way in turn." },
  { mode: "isokinetic", name: "Constant speed", what: "The foot moves at one set speed whatever the patient does; the patient pushes with it (or against it)." },
  { mode: "isotonic", name: "Push against resistance", what: "The foot stays still until the patient pushes harder than the resistance set; then it moves with the push." },
  { mode: "assist_as_needed", name: "Guided, with help as needed", what: "The foot follows a plan; the robot helps only as much as the patient needs to keep up." },
  { mode: "active_rom", name: "Active range", what: "The foot moves freely with the patient: they move it as far as they can, each way in turn." },
];
export const MODE_NAME = Object.fromEntries(MODES.map((m) => [m.mode, m.name]));
export const isActiveKind = (kind) => kind in MODE_NAME && kind !== "passive";

/// "push towards plantarflexion" for the sign asked of `motion`.
export const pushWords = (motion, sign) => {
  const [pos, neg] = DIRECTIONS[motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  return sign > 0 ? pos : sign < 0 ? neg : "";
};

/// The admittance modes: the foot moves when the patient pushes (docs/training-modes.md).
export const isAdmittanceKind = (kind) => kind === "isotonic" || kind === "assist_as_needed" || kind === "active_rom";

/// "each way", "towards plantarflexion" for a `directions` setting.
const waysWords = (directions, pos, neg) => (directions === "positive" ? `towards ${pos}` : directions === "negative" ? `towards ${neg}` : "each way");

/// A program in one line: "Hold and push at plantarflexion 5°, 3 × 5 s each way, 10 s rest".
export function activeWords(a) {
  if (!a) return "";
  const [pos, neg] = DIRECTIONS[a.motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  const side = a.side && a.side !== "unknown" ? ` · ${a.side} foot` : "";
  if (a.mode === "isotonic")
    return `Push against ${num(a.resist_nm)} N·m between ${neg} ${num(a.negative_deg)}° and ${pos} ${num(a.positive_deg)}°: ` +
      `${a.repetitions} stroke${a.repetitions === 1 ? "" : "s"} each way, at most ${num(a.duration_s)} s${side}`;
  if (a.mode === "assist_as_needed") {
    const p = a.plan || {};
    const reps = p.cycles ?? 1;
    return `Guided with help as needed: ${pos} ${num(p.amplitude_deg)}° / ${neg} ${num(p.amplitude_neg_deg ?? p.amplitude_deg)}° at ` +
      `${num(p.omega_max_deg_s)} °/s, ${reps} repetition${reps === 1 ? "" : "s"}${side}`;
  }
  if (a.mode === "active_rom") return `Active range: as far as the patient can, ${waysWords(a.directions, pos, neg)}, ${num(a.attempt_s)} s each${side}`;
  if (a.mode === "isometric") {
    const one = (d) => (Math.abs(d) < 0.25 ? "neutral" : `${d > 0 ? pos : neg} ${num(Math.abs(d))}°`);
    const at = (a.angles_deg?.length > 1 ? a.angles_deg : [a.angle_deg ?? 0]).map(one).join(", then ");
    const ways = waysWords(a.directions, pos, neg);
    return `Hold and push at ${at}: ${a.contractions_per_direction} × ${num(a.contraction_s)} s ${ways}, ${num(a.rest_s)} s rest${side}`;
  }
  const how = (c) => (c === "eccentric" ? "pushing against the motion" : "pushing with the motion");
  return `Constant speed ${num(a.speed_deg_s)} °/s from ${neg} ${num(a.negative_deg)}° to ${pos} ${num(a.positive_deg)}°, ` +
    `${a.repetitions} repetition${a.repetitions === 1 ? "" : "s"}: towards ${pos} ${how(a.positive_stroke)}, back ${how(a.negative_stroke)}${side}`;
}

/// What the patient is told in a phase (telemetry's `active`) of a program of `mode`.
export function phaseWords(motion, act, mode) {
  if (!act) return "";
  switch (act.phase) {
    case "interactive":
      if (mode === "active_rom") return `Move as far as you can towards ${pushWords(motion, act.push_sign || 1)}`;
      if (mode === "assist_as_needed") return "Move with the blue line";
      return act.push_sign ? `Pushing towards ${pushWords(motion, act.push_sign)}: keep going` : "Push harder than the resistance to move the foot";
    case "positioning": return "Moving to the start: relax";
    case "tare": return "Relax: measuring the zero";
    case "contraction": return `Push towards ${pushWords(motion, act.push_sign)}!`;
    case "rest": return "Rest";
    case "stroke": return act.push_sign ? `Push towards ${pushWords(motion, act.push_sign)} as it moves` : "Moving";
    case "returning": return "Done: back to neutral, relax";
    default: return cap(act.phase || "");
  }
}

/// A result's peak in words, "at the robot's limit" when the device held the most it could.
export const peakWords = (r) => (r.peak_nm < 0.05 ? "0 N·m (no push this way)"
  : `${num(r.peak_nm)} N·m${r.at_device_limit ? " (at the robot's limit)" : ""}`);

/// The agonist/antagonist ratio in words.
export function ratioWords(motion, summary) {
  const [pos, neg] = DIRECTIONS[motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  const r = summary?.agonist_antagonist_ratio;
  return Number.isFinite(r) ? `${cap(pos)} : ${neg} = ${num(r, 2)}` : `${cap(pos)} : ${neg} ratio: needs both ways pushed (at least 1 N·m)`;
}
