// The History tab's sessions from the clinic's other robots (docs/clinic.md, "History from every
// robot"): a patient of the clinic brings their sessions (GET /patients/{id}/clinic-sessions, the
// other robots' summaries) and assessments (GET /patients/{id}/assessments, those with `robot`)
// from every robot. Each is a row labelled "on robot X", with the ankle, the pain and the notes
// that robot sent, read-only: no recording to save, no notes to edit, nothing to run again, not
// opened as one of this robot's sessions. On the progress chart their ranges are rings of their
// own, "on another robot" (history.js).
import { get } from "./api.js";
import { sideShort } from "./sides.js";
import { tableRow } from "./ui.js";
import { MOTION_NAME, PROFILE_NAME, assessmentSummary, dateTime, duration, motionOf, num, outcomeWords, painText } from "./words.js";

/// What the other robot sent of a session besides its figures (docs/clinic.md, "A session's
/// side, notes and pain"): absent from a records service before them.
const details = (s) => ({ side: s.side, notes: s.notes || "", pain_before: s.pain_before, pain_after: s.pain_after });

/// The other robots' sessions and assessments of patient `id`, newest first, each
/// {robot, at, kind, words, outcome, started_by, length_s, side, notes, pain_before, pain_after}
/// and, for the progress chart, {motion, posDeg, negDeg, plotted} (the range reached or assessed
/// each way, degrees; plotted: a range that is the patient's progress, not one a safety stop ended
/// or nothing reached); an assessment once (its summary too is among the sessions).
export async function otherRobotsSessions(id) {
  const [summaries, assessments] = await Promise.all([get(`/patients/${id}/clinic-sessions`), get(`/patients/${id}/assessments`)]);
  const found = (a, sign) => a.assessment_result?.directions.find((d) => d.sign === sign)?.reached_deg ?? null;
  const assessed = assessments.filter((a) => a.robot).map((a) => ({
    robot: a.robot, id: a.id, at: a.started_at, kind: "assessment", started_by: a.started_by,
    motion: motionOf(a), posDeg: found(a, 1), negDeg: found(a, -1), plotted: !!a.assessment_result?.directions.length,
    length_s: a.started_at && a.ended_at ? a.ended_at - a.started_at : null,
    words: `Range assessment: ${a.assessment_result ? assessmentSummary(a.assessment_result) : "no result"}`,
    outcome: outcomeWords({ state: a.state, end_reason: a.end_reason }), ...details(a),
  }));
  const known = new Set(assessed.map((a) => `${a.robot}:${a.id}`));
  const ran = summaries.filter((s) => !known.has(`${s.robot}:${s.session_id}`)).map((s) => ({
    robot: s.robot, id: s.session_id, at: s.started_unix_s || s.ended_unix_s, kind: "session", started_by: s.started_by,
    length_s: s.duration_s, motion: s.motion, posDeg: s.rom_positive_deg, negDeg: s.rom_negative_deg,
    plotted: s.repetitions > 0 && s.outcome !== "aborted",
    words: `${MOTION_NAME[s.motion] || s.motion}: ${PROFILE_NAME[s.profile] || s.profile}, ${s.repetitions} of ${s.cycles_planned} repetitions; best ${num(s.rom_positive_deg)}° / ${num(s.rom_negative_deg)}°`,
    outcome: outcomeWords({ state: s.outcome }), ...details(s),
  }));
  return [...assessed, ...ran].sort((a, b) => (b.at ?? 0) - (a.at ?? 0));
}

/// The History table's row of another robot's session `s` (otherRobotsSessions): the robot named
/// where the exercise is, no buttons.
export function otherRobotRow(s) {
  const label = document.createElement("span");
  label.className = "robot-label";
  label.dataset.testid = "history-robot";
  label.textContent = `on robot ${s.robot}`;
  const exercise = document.createElement("span");
  exercise.append(label, " ", s.words);
  const tr = tableRow([dateTime(s.at), sideShort(s.side), s.length_s ? duration(s.length_s) : "—", s.started_by || "—", exercise, s.outcome, painText(s), s.notes, ""]);
  tr.className = "from-robot";
  tr.dataset.robot = s.robot;
  tr.dataset.robotSession = String(s.id);
  tr.dataset.testid = "history-robot-row";
  tr.title = `Recorded on robot ${s.robot}: read-only here`;
  return tr;
}

/// The other robots' ranges of `motion` on the progress chart, oldest first: {x, pos, neg, robots}
/// (a point each way per session or assessment; neg as a negative angle, as the chart draws it).
export function otherRobotsProgress(others, motion) {
  const shown = others.filter((o) => o.plotted && o.motion === motion && Number.isFinite(o.at)).sort((a, b) => a.at - b.at);
  return {
    x: shown.map((o) => o.at), pos: shown.map((o) => o.posDeg ?? null), neg: shown.map((o) => (o.negDeg === null ? null : -o.negDeg)),
    robots: [...new Set(shown.map((o) => o.robot))], sessions: shown.filter((o) => o.kind === "session").length,
    assessments: shown.filter((o) => o.kind === "assessment").length,
  };
}
