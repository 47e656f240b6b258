// Whether a guided session's patient's share of the work means anything (docs/training-modes.md,
// "Assist-as-needed"): the share counts whatever of the relaxed ankle's spring and the foot's
// weight τ_passive misses as the patient's work, and τ_passive comes from the patient's last
// assessment of the session's motion (zero without one, where a relaxed patient's share reads
// about half: a number that means nothing). The server takes the last assessment with a result
// for that motion when the session starts; so does this, from GET /patients/{id}/assessments.
import { get } from "./api.js";

/// What the screen says in place of a share that cannot be measured.
export const SHARE_NOT_MEASURABLE = "not measurable without an assessment of this motion";

const known = new Map();  // `${patient}:${motion}:${before}` → Promise<boolean>

/// Whether stored guided session `s` had an assessment of its motion before it started (true
/// for the other modes: their results have no share). Sets `s.share_measurable` too.
export async function shareMeasurable(s) {
  if (s.active?.mode !== "assist_as_needed") return true;
  const before = s.started_at ?? Date.now() / 1000;
  const key = `${s.patient_id}:${s.active.motion}:${before}`;
  if (!known.has(key)) {
    known.set(key, get(`/patients/${s.patient_id}/assessments`).then((list) => list.some((a) =>
      a.assessment_result?.motion === s.active.motion && (a.started_at ?? Infinity) < before &&
      Object.values(a.assessment_result.curves || {}).some((c) => c?.length))).catch(() => true));
  }
  s.share_measurable = await known.get(key);
  return s.share_measurable;
}
