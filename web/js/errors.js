// The API's errors in a clinician's words (issue 28 finding 10): every error code the API can
// give (docs/openapi.json's Error codes) has a sentence here, the field it names said the
// clinic's way, numbers as a therapist reads them. The API's own field names and messages stay
// the API's: they never reach the screen (tests/web/words_tests.mjs walks every code).
import { state } from "./ui.js";
import { ROM_NAMES, STATE_WORDS, cap, duration, num } from "./words.js";

/// The fields the API names in its errors (without a "plan." or "assessment." prefix), as a
/// therapist calls them.
export const FIELD_WORDS = {
  username: "the user name", password: "the password", role: "the role", disabled: "the account's status",
  pseudonym: "the patient code", display_name: "the name on this tablet", force_limit_n: "the largest force on the foot",
  rom_limits_deg: "the patient's range of motion", patient_id: "the patient", plan: "the plan", notes: "the notes",
  pain_before: "the pain before the session", pain_after: "the pain after the session", confirm_raise: "the confirmation",
  amplitude_deg: "the first direction's angle", amplitude_neg_deg: "the second direction's angle",
  omega_max_deg_s: "the speed", ramp_s: "the time to full speed", cycles: "the number of repetitions",
  hold_s: "the hold at each end", warmup_cycles: "the warm-up repetitions", warmup_start_fraction: "the warm-up's first size",
  motion: "the movement", profile: "the movement's shape", speed_deg_s: "the speed", margin_deg: "the margin",
  max_positive_deg: "the furthest angle in the first direction", max_negative_deg: "the furthest angle in the second direction",
  directions: "the directions", torque_threshold_nm: "the resistance that ends a direction", mode: "the exercise",
  angle_deg: "the angle", angles_deg: "the angles", contraction_s: "the contraction time", rest_s: "the rest time", repetitions: "the repetitions",
  contractions_per_direction: "the contractions per direction", torque_limit_nm: "the largest torque",
  positive_deg: "the first direction's angle", negative_deg: "the second direction's angle", side: "the side",
  positive_stroke: "the first direction's stroke", negative_stroke: "the second direction's stroke",
  spasm_rate_nm_s: "the spasm detection", torque_cutoff_hz: "the torque filter", active: "the exercise",
  assessment: "the assessment", "Idempotency-Key": "the tap's key", name: "the name", library_plan_id: "the library plan",
  progression: "the widening", "progression.step_deg": "the widening step", "progression.per": "how often it widens", retired: "the plan's status",
  ...Object.fromEntries(ROM_NAMES.map((n) => [`rom_limits_deg.${n}`, `the ${n} limit`])),
};

/// A field named by the API, as a therapist says it; never the API's identifier.
export function fieldWords(field) {
  // An active program's plan is "active.plan.…": every prefix goes.
  const bare = String(field || "").replace(/^((plan|assessment|active)\.)+/, "");
  return FIELD_WORDS[bare] || FIELD_WORDS[field] || "one of the values";
}

/// What `field` may be, where the tablet knows it (the device's and the patient's limits).
function allowed(field) {
  const lim = state.limits;
  if (field === "force_limit_n") return lim ? ` It must be 1 to ${num(lim.force_limit_n, 0)} N (the device's limit).` : "";
  const rom = String(field || "").match(/^rom_limits_deg\.(\w+)$/)?.[1];
  if (rom && lim) return ` It must be 0 to ${num(lim.rom_limits_deg[rom])}° (the device's range).`;
  if (field === "pseudonym") return " A patient code is 1 to 64 letters (any alphabet), digits, spaces, '-', '_' or '.', without a space first or last.";
  if (field === "password") return " It needs at least 8 characters.";
  if (field === "username") return " A user name is 1 to 64 letters, digits, '.', '_', '-' or '@'.";
  if (field === "pain_before" || field === "pain_after") return " Pain is rated 0 to 10.";
  return "";
}

/// The robot's states as the end of "Not possible while the robot is …".
const WHILE_WORDS = {
  idle: "switched off: press Reset & home first", moving_to_neutral: "moving to neutral: wait until it is ready",
  ready: "ready", running: "running a session: wait for it to end, or stop it", paused: "paused: resume or stop the session first",
  stopping: "returning to neutral: wait a moment", completed: "finishing a session", stopped: "finishing a session",
  aborted: "stopped for safety: check the patient, then Reset & home",
};

function wrongStateWords(message) {
  const m = String(message || "");
  if (/latched/.test(m)) return "A safety stop is active: check the patient, then Reset & home.";
  if (/hazard is still present/.test(m)) return "The cause of the stop is still there (see the red message above): remove it first.";
  if (/no plan/.test(m)) return "No session is prepared: choose a plan and press Use this plan first.";
  if (/did not answer/.test(m)) return "The robot's controller did not answer: try again, and call the technician if it persists.";
  const device = m.match(/while the device is (\w+)/)?.[1];
  if (device) return `Not possible while the robot is ${WHILE_WORDS[device] || "busy"}.`;
  const session = m.match(/the session is (\w+)/)?.[1];
  if (session) return `This session is over (${(STATE_WORDS[session] || "ended").toLowerCase()}): prepare a new one with Use this plan.`;
  return "Not possible in the robot's present state: check the status at the top.";
}

/// The planner's refusals that say why in the paper's terms (T_1, T_e), in the clinic's words;
/// null for the others.
const PLAN_REASONS = [
  [/quarter excursion/, "The time to full speed is too long for this angle and speed: shorten it to at most a quarter of each movement, or make the angle larger."],
];
export function planReason(e) {
  const hit = PLAN_REASONS.find(([re]) => re.test(String(e?.message || "")));
  return hit ? hit[1] : null;
}

/// A sentence per error code; `e` is the ApiError (status, code, field, message).
const CODE_WORDS = {
  bad_request: () => "The tablet sent a request the server could not read: reload the page.",
  bad_host: () => "The tablet's address is wrong: open the robot's page again from its usual address.",
  bad_json: () => "The tablet sent a request the server could not read: reload the page.",
  too_deep: () => "The tablet sent a request the server could not read: reload the page.",
  invalid_type: (e) => `Check ${fieldWords(e.field)}: it is not the kind of value expected.`,
  unauthorized: () => "You are logged out: log in again.",
  bad_credentials: () => "Wrong user name or password.",
  account_disabled: () => "This account is disabled. Ask an admin to enable it.",
  forbidden: () => "Your account may not do this. Ask an admin.",
  bad_origin: () => "This page was opened from an address the robot does not trust: open it from the robot's usual address.",
  not_found: () => "That is no longer there: it may have been removed or ended on another tablet. Reload the page.",
  method_not_allowed: () => "The tablet asked for something the server does not offer: reload the page.",
  wrong_state: (e) => wrongStateWords(e.message),
  conflict: (e) => (e.field === "username" || /^user /.test(e.message || "") ? "That user name is taken: choose another."
    : e.field === "name" ? "Another plan in the library has this name: choose another."
      : "Another patient has this code: choose another."),
  session_active: () => "This patient's session is running: stop it before changing the limits.",
  too_large: () => "That is too long to save: shorten it.",
  payload_too_large: () => "That is too long to save: shorten it.",
  uri_too_long: () => "The tablet's request was too long: reload the page.",
  upgrade_required: () => "The live connection could not be opened: reload the page.",
  missing_field: (e) => `Fill in ${fieldWords(e.field)}.`,
  out_of_range: (e) => `${cap(fieldWords(e.field))} is outside what is allowed.${allowed(e.field)}`,
  unknown_field: () => "The tablet sent something the server does not know: reload the page.",
  invalid_plan: (e) => planReason(e) || `This plan cannot be built: check ${fieldWords(e.field)}.`,
  plan_too_long: () => `The plan lasts longer than a session may${state.limits ? ` (at most ${duration(state.limits.max_session_s)})` : ""}: use fewer repetitions or minutes.`,
  plan_out_of_limits: () => "The plan goes beyond the patient's or the robot's limits: make the angles or the speed smaller.",
  too_many_attempts: () => "Too many wrong passwords: wait a minute, then try again.",
  too_many_tickets: () => "Too many live connections were opened: close the robot's page on other tabs, then reload.",
  headers_too_large: () => "The tablet's request was too large: reload the page.",
  internal: () => "The robot's server could not do this: try again, and call the technician if it persists.",
  out_of_memory: () => "The robot's server is short of memory: try again in a moment, and call the technician if it persists.",
  busy: () => "The robot's server is busy: try again in a moment.",
  too_many_connections: () => "Too many tablets are connected: close the robot's page on one, then try again.",
  invalid_assessment: (e) => `This assessment cannot be run: check ${fieldWords(e.field)}.`,
  invalid_active: (e) => planReason(e) || `This exercise cannot be run: check ${fieldWords(e.field)}.`,
  not_an_assessment: () => "Only a range assessment's result can become the patient's limits.",
  no_result: () => "This assessment has no result to use: it did not finish a direction.",
  device_refused: () => "The robot was refused at start-up (see the red message above): nothing can move until the technician fixes it.",
  raise_unconfirmed: () => "Raising a limit needs your confirmation.",
  not_a_possible_duplicate: () => "The clinic no longer names that patient as possibly the same person: reload the patients.",
  too_long: () => "The patient's record would be too long to reach the clinic's other robots: remove a goal or shorten the goals' notes. Nothing was changed.",
  idempotency_key_reused: () => "The tablet sent two different plans for one tap: press Use this plan again.",
  nothing_to_continue: () => "This session has no repetitions left to continue: only a stopped session's remaining ones can be.",
  already_continued: () => "This session's remaining repetitions are already a session of their own: see History.",
  plan_retired: () => "This library plan is retired: choose another one, or bring it back into the library.",
  own_account: () => "You cannot disable your own account: another admin must do it (log in as that admin).",
  last_admin: () => "This is the only admin account left: add another admin account (New account, role Admin) before disabling this one.",
};

/// Every code the API can give has words here (the browser test compares with docs/openapi.json).
export const ERROR_CODES = Object.keys(CODE_WORDS);

/// The error `e` (an ApiError, or any Error) in plain words.
export function errorWords(e) {
  const words = CODE_WORDS[e?.code];
  if (words) return words(e);
  if (e?.status >= 500) return CODE_WORDS.internal(e);
  if (e instanceof TypeError) return "No connection to the robot's server: check the network, then try again.";
  return "That did not work: check what you entered and try again.";
}

/// The planner's notes (POST /plans/preview `warnings`, "code: text") in words.
const WARNING_WORDS = {
  sine_not_at_rest: "A sine wave starts and ends at full speed: the session adds a gentle start and a gentle stop of its own.",
};
export const warningWords = (w) => WARNING_WORDS[String(w).match(/^([a-z_]+)/)?.[1]] || "The planner has a note on this plan: check the preview.";
