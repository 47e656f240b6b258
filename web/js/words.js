// What the therapist reads: clinical words for motions, directions, states and hazards, and
// the formatting of angles, times and dates. Engineering names (SPARC, jerk, drive states)
// stay in the "Details" view.

export const ROM_NAMES = ["plantarflexion", "dorsiflexion", "inversion", "eversion", "adduction", "abduction"];
export const AXIS = { plantarflexion_dorsiflexion: 0, inversion_eversion: 1, adduction_abduction: 2 };
/// The positive and the negative direction of each motion (docs/kinematics.md signs).
export const DIRECTIONS = {
  plantarflexion_dorsiflexion: ["plantarflexion", "dorsiflexion"],
  inversion_eversion: ["inversion", "eversion"],
  adduction_abduction: ["adduction", "abduction"],
};
export const MOTION_NAME = {
  plantarflexion_dorsiflexion: "Plantarflexion / dorsiflexion",
  inversion_eversion: "Inversion / eversion",
  adduction_abduction: "Adduction / abduction",
};
export const PROFILE_NAME = {
  blended: "Smooth ends (recommended)",
  trapezoid: "Straight ramps",
  scurve: "Extra-smooth ramps",
  minjerk: "Minimum-jerk curve",
  sine: "Sine wave",
};

export const cap = (s) => (s ? s[0].toUpperCase() + s.slice(1) : s);
/// A session's pain (0-10) before and after, "—" where not asked.
export const painText = (s) => `${s.pain_before ?? "—"} → ${s.pain_after ?? "—"}`;

/// A number as shown: `digits` decimals, trailing zeros dropped; a value that rounds to zero is
/// "0", never "-0" (a stroke's −0.01 J of work is none).
export const num = (v, digits = 1) => {
  if (!Number.isFinite(v)) return "—";
  const text = v.toFixed(digits).replace(/\.0+$/, "");
  return text === "-0" ? "0" : text;
};

/// A signed angle of `motion` in words: "plantarflexion 12.3°", "dorsiflexion 4.0°", "neutral".
export function angleWords(motion, deg) {
  const [pos, neg] = DIRECTIONS[motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  if (!Number.isFinite(deg)) return "—";
  if (Math.abs(deg) < 0.25) return "neutral 0°";
  return `${deg > 0 ? pos : neg} ${Math.abs(deg).toFixed(1)}°`;
}

/// A plan in one line: "Plantarflexion 12° / dorsiflexion 8° at 5 °/s, 3 repetitions".
export function planWords(plan) {
  const [pos, neg] = DIRECTIONS[plan.motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  const negDeg = plan.amplitude_neg_deg ?? plan.amplitude_deg;
  const reps = plan.cycles ?? 1;
  return `${cap(pos)} ${num(plan.amplitude_deg)}° / ${neg} ${num(negDeg)}° at ${num(plan.omega_max_deg_s)} °/s, ` +
    `${reps} repetition${reps === 1 ? "" : "s"}`;
}

/// The motion of a session: therapy, assessment or active.
export const motionOf = (s) => (s?.plan || s?.assessment || s?.active)?.motion || "plantarflexion_dorsiflexion";

/// The directions a range assessment moves in, in its order: [[sign, name], ...].
export function assessedDirections(spec) {
  const [pos, neg] = DIRECTIONS[spec.motion] || DIRECTIONS.plantarflexion_dorsiflexion;
  const all = [[1, pos], [-1, neg]];
  return spec.directions === "positive" ? all.slice(0, 1) : spec.directions === "negative" ? all.slice(1) : all;
}

/// An assessment in one line: "Range assessment: plantarflexion, then dorsiflexion, until 10 N·m at 2 °/s".
export function assessmentWords(spec) {
  if (!spec) return "Range assessment";
  const names = assessedDirections(spec).map(([, n]) => n).join(", then ");
  return `Range assessment: ${names}, until the resistance reaches ${num(spec.torque_threshold_nm)} N·m, at ${num(spec.speed_deg_s)} °/s`;
}

/// An assessment's result in one line: "Plantarflexion 17.9°, dorsiflexion 9.8°".
export function assessmentSummary(result) {
  const found = result?.directions || [];
  if (!found.length) return "no range found";
  return cap(found.map((d) => `${d.direction} ${d.reached_deg.toFixed(1)}°`).join(", "));
}

/// Why a direction of an assessment stopped, in words.
export function stopWords(d, spec) {
  if (d.stop === "torque_threshold") return `resistance reached ${num(spec?.torque_threshold_nm ?? d.resistance_nm)} N·m`;
  if (d.stop === "range_end") {
    const set = d.sign > 0 ? spec?.max_positive_deg : spec?.max_negative_deg;
    return Number.isFinite(set) ? `reached the furthest angle set (${num(set)}°)` : "reached the end of the device's range";
  }
  return String(d.stop || "—").replaceAll("_", " ");
}

/// A plan's violation (POST /plans/preview) in words: what would happen, against which limit.
export function planViolationWords(v) {
  const at = ` (first at ${clock(v.t_s)})`;
  if (ROM_NAMES.includes(v.limit))
    return `${cap(v.limit)} would reach ${num(v.value)}°: a plan may go up to ${num(v.max)}° for this patient${at}.`;
  if (v.limit === "angular_speed") return `The speed would reach ${num(v.value)} °/s, over the device's ${num(v.max)} °/s${at}.`;
  if (v.limit === "angular_acceleration")
    return `The foot would speed up at ${num(v.value)} °/s², over the device's ${num(v.max)} °/s²: use a longer time to full speed${at}.`;
  if (v.limit.startsWith("stroke")) return `The robot would reach the end of its travel (${v.limit.replace("stroke_", "")})${at}: use smaller angles.`;
  return `${v.limit}: ${num(v.value)} over ${num(v.max)}${at}.`;
}

const LIMIT_NAMES = [...ROM_NAMES, "force_limit_n"];
const limitOf = (p, n) => (n === "force_limit_n" ? p?.force_limit_n : p?.rom_limits_deg?.[n]);
const limitText = (n, v) => (n === "force_limit_n" ? `${num(v, 0)} N` : `${num(v)}°`);
const limitName = (n) => (n === "force_limit_n" ? "force" : n);

/// What a change of limits does, from `before` to `after` ({rom_limits_deg, force_limit_n}, any
/// limit missing in `after` unchanged): every change and the raises among them, in words
/// ("plantarflexion 5° → 6.5°").
export function limitChanges(before, after) {
  const changes = [], raises = [];
  for (const n of LIMIT_NAMES) {
    const was = limitOf(before, n), now = limitOf(after, n);
    if (!Number.isFinite(now) || !Number.isFinite(was) || Math.abs(now - was) < 0.05) continue;
    const words = `${limitName(n)} ${limitText(n, was)} → ${limitText(n, now)}`;
    changes.push(words);
    if (now > was) raises.push(words);
  }
  return { changes, raises };
}

/// The question before a raise of limits: [title, text, OK label].
export function raiseQuestion(pseudonym, raises, others = []) {
  return ["Raise this patient's limits?",
    `This raises ${pseudonym}'s ${raises.join(", ")}${others.length ? ` (and changes ${others.join(", ")})` : ""}. ` +
    "Raise a limit only when you have checked the patient can go that far. The change is recorded with your name.",
    "Raise the limits"];
}

/// 75 → "1:15", 3725 → "1:02:05".
export function clock(seconds) {
  if (!Number.isFinite(seconds) || seconds < 0) return "—";
  const s = Math.round(seconds);
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), r = s % 60;
  const mm = h ? String(m).padStart(2, "0") : String(m);
  return `${h ? `${h}:` : ""}${mm}:${String(r).padStart(2, "0")}`;
}

/// 75 → "1 min 15 s", 40 → "40 s".
export function duration(seconds) {
  if (!Number.isFinite(seconds) || seconds < 0) return "—";
  const s = Math.round(seconds);
  const m = Math.floor(s / 60), r = s % 60;
  if (m >= 60) return `${Math.floor(m / 60)} h${m % 60 ? ` ${m % 60} min` : ""}`;
  return m ? `${m} min${r ? ` ${r} s` : ""}` : `${r} s`;
}

// One date format everywhere on the screen, the tablet's own (its language and region, Intl);
// the API and the files keep ISO 8601 (isoDateTime).
const DATE_TIME = new Intl.DateTimeFormat(undefined, { dateStyle: "medium", timeStyle: "short" });
const DATE = new Intl.DateTimeFormat(undefined, { dateStyle: "medium" });
const TIME = new Intl.DateTimeFormat(undefined, { timeStyle: "short" });
const when = (unixS, format) => (Number.isFinite(unixS) ? format.format(new Date(unixS * 1000)) : "—");
/// Unix seconds → the date and time in the tablet's format and time zone ("19 Dec 2026, 15:43").
export const dateTime = (unixS) => when(unixS, DATE_TIME);
/// Unix seconds → the date alone, in the same format (chart ticks).
export const dateOnly = (unixS) => when(unixS, DATE);
/// Unix seconds → the time of day alone, in the same format.
export const timeOnly = (unixS) => when(unixS, TIME);
/// Unix seconds → ISO 8601 in UTC, for files (CSV) as in the API.
export const isoDateTime = (unixS) => (Number.isFinite(unixS) ? new Date(unixS * 1000).toISOString().replace(/\.\d{3}Z$/, "Z") : "");

/// Session and device states as a therapist says them.
export const STATE_WORDS = {
  idle: "Motors off",
  refused: "ROBOT REFUSED",
  homing: "Finding the legs' home (device empty)",
  moving_to_neutral: "Moving to neutral",
  ready: "Ready",
  running: "Running",
  paused: "Paused",
  stopping: "Returning to neutral",
  completed: "Finished",
  stopped: "Stopped",
  aborted: "Safety stop",
  created: "Prepared, not started",
  interrupted: "Interrupted (the robot restarted)",
};
export const stateWords = (s) => STATE_WORDS[s] || s || "—";

/// The foot still moves (the telemetry's measured rates, °/s): a pause is not yet at rest.
/// Moving: any axis faster than 0.3 °/s, or (`moving`, from app.js) within the last 0.3 s — a
/// foot braking to a pause swings through zero speed, which is not yet at rest.
export const footMoving = (d) => d?.moving ?? (d?.rate_deg_s || []).some((v) => Math.abs(v) > 0.3);

/// The device's state in the header, true to what the robot does: "Pausing…" until the foot is
/// at rest, "Ready" (not the last session's end) once a new session is prepared.
export function deviceStateWords(d, run) {
  if (d.state === "paused" && footMoving(d)) return "Pausing…";
  if (run?.state === "created" && (d.state === "completed" || d.state === "stopped")) return "Ready";
  return stateWords(d.state);
}

/// A session's state on the Run tab: "Pausing…" until the foot is at rest.
export const runStateWords = (s, d) => (s === "paused" && d?.state === "paused" && footMoving(d) ? "Pausing…" : stateWords(s));

/// Where a stop left the motors, from the drives' states (GET /device, or the coarse `motors`
/// of GET /device/summary without a token).
export function motorsAfterStopWords(motors) {
  if (motors === "off") return "The robot has stopped; its motors are off.";
  if (motors === "stopping") return "The robot is stopping…";
  if (motors === "on") return "The robot has stopped and holds the foot; its motors are on.";
  if (motors === "fault") return "The robot has stopped; a motor reports a fault.";
  return "The robot is stopping; the motors' state is not known yet.";
}

/// The drives' states (GET /device) in one word: on, off, stopping, fault or mixed.
export function motorsOf(drives) {
  const words = (drives || []).map((dr) => motorWords(dr.state));
  if (!words.length) return "unknown";
  if (words.includes("FAULT")) return "fault";
  if (words.includes("stopped")) return "stopping";
  return words.every((w) => w === "off") ? "off" : words.every((w) => w === "on") ? "on" : "mixed";
}

/// What happened and what to do next, per hazard (docs/safety.md).
export const HAZARD_HELP = {
  estop: ["Emergency stop pressed", "Check the patient. When it is safe, press Reset & home."],
  stop_button: ["The patient's stop button was pressed", "Release the button, check the patient, then Reset & home."],
  strap_opened: ["The foot strap opened", "Close the strap around the foot, then Reset & home."],
  force_over_limit: ["The force on the foot went over the limit", "Ask about pain or spasm. Lower the angles or the speed before trying again."],
  force_fluctuation: ["The force on the foot changed abruptly", "Check that the foot is strapped firmly and the patient is relaxed."],
  load_reversal: ["The patient pushed against the motion", "The robot went back to neutral and paused. Ask the patient, then resume or stop."],
  rom_exceeded: ["The ankle went beyond its allowed range", "Check the patient's range limits and the plan, then Reset & home."],
  stroke_exceeded: ["The robot reached the end of its travel", "Reset & home; call service if this repeats."],
  speed_exceeded: ["The ankle moved faster than allowed", "Lower the speed of the plan, then Reset & home."],
  acceleration_exceeded: ["The ankle sped up faster than allowed", "Use a longer time to full speed, then Reset & home."],
  tracking_error: ["The robot could not follow the planned motion", "Check for resistance or an obstruction, then Reset & home."],
  drive_fault: ["A motor reported a fault", "Reset & home; call service if it repeats."],
  emcy: ["A motor reported a problem", "Reset & home; call service if it repeats."],
  heartbeat_loss: ["A part of the robot stopped answering", "Check the robot's cables and power, then Reset & home."],
  node_reboot: ["A part of the robot restarted", "Check the patient, then Reset & home."],
  bus_off: ["The robot's internal connection failed", "Check the robot's cables, then Reset & home."],
  deadman: ["Paused: the controlling tablet lost contact", "Keep this page open while a session runs. Check the patient, then Resume."],
  restart: ["Robot started", "Check the patient, then Reset & home."],
  feedback_timeout: ["The motors' position reports stopped arriving", "Check the robot's cables, then Reset & home."],
  master_loss: ["The motors lost contact with the controller and stopped by themselves; the strap was released", "Check the patient, then Reset & home."],
  node_not_operational: ["A motor or the strap unit stopped taking commands", "Reset & home; call service if it repeats."],
  can_error: ["The robot's internal connection failed", "The motors stopped on their own. Call service to check the connection."],
  load_cell_stuck: ["A force sensor stopped responding", "Call service: a force sensor may be faulty."],
  force_missing: ["A force sensor stopped reporting", "Nothing moves without force readings. Check the robot's cables, then Reset & home; call service if it repeats."],
  pdo_length: ["A part of the robot sent data the controller cannot read", "Call service: a motor's configuration does not match this controller."],
  runaway: ["The foot plate moved faster than the exercise allows", "Check the patient; call service if it repeats: a motor may not be holding its position."],
  spasm: ["The patient's torque rose suddenly (a spasm?)", "Check the patient and release the foot if needed; Reset & home when they are relaxed."],
  virtual_wall: ["The foot reached the exercise's range limit", "Check the patient; Reset & home. Narrow the exercise if it repeats."],
  homing_error: ["A leg could not find its home", "Check the legs for an obstacle or a faulty limit switch; Reset & home with the strap open."],
  homing_timeout: ["Homing took too long", "Check that nothing blocks the legs; Reset & home with the strap open."],
  homing_speed: ["A leg moved too fast while homing", "Check the drives; Reset & home with the strap open."],
  homing_travel: ["A leg went further than its stroke while homing", "Check the leg's limit switches; Reset & home with the strap open."],
  homing_strap_closed: ["The strap closed while the legs were homing", "Homing needs the device empty: open the strap, take the foot out, then Reset & home."],
  pose_unknown: ["The robot could not work out the foot plate's angle", "Check the patient; call service: a position sensor may be faulty."],
  encoder_jump: ["A position reading jumped", "Call service: a position sensor may be faulty."],
  torque_over_limit: ["The resistance went over the assessment's safe limit",
    "The motors stopped and the strap was released. Check the patient's ankle, then Reset & home; use a lower resistance threshold."],
};
export function hazardWords(kind) {
  return HAZARD_HELP[kind] || [`Safety stop (${String(kind).replaceAll("_", " ")})`, "Check the patient, then Reset & home."];
}

/// Why a session ended (GET /sessions `end_reason`, the WebSocket's session end) where it is not
/// a safety stop's hazards or the therapist's Stop: what the therapist can do about it.
export const END_REASON_WORDS = {
  not_at_rest: "Not started: the patient was pushing while the zero was taken. Ask them to relax, then start again.",
};

/// How a session ended, from its state and stop reason (GET /sessions).
export function outcomeWords(s) {
  switch (s.state) {
    case "completed": return "Completed";
    case "stopped":
      if (s.stopped_by) return `Stopped by ${s.stopped_by}`;
      return END_REASON_WORDS[s.end_reason] || "Stopped early";
    case "aborted": {
      const reasons = (s.end_reason || "").split(",").filter(Boolean).map((k) => hazardWords(k)[0]);
      return `Safety stop${reasons.length ? `: ${reasons.join("; ")}` : ""}`;
    }
    case "interrupted": return "Interrupted: the robot restarted during the session";
    case "created": return "Not started";
    default: return stateWords(s.state);
  }
}

/// Motor state names of the CiA 402 drives, for the Details view.
export const motorWords = (state) => ({
  operation_enabled: "on", switch_on_disabled: "off", ready_to_switch_on: "off", switched_on: "off",
  fault: "FAULT", fault_reaction_active: "FAULT", quick_stop_active: "stopped",
}[state] || state);
