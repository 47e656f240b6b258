// Whether the Run tab's prepared session still fits its patient: limits lowered after it was
// prepared (on this tablet or another) make it unusable, and the Run tab says so at once, with
// why, and draws the new limits. The server's own check (POST /plans/preview with the
// patient) decides; Start then stays off. A session that has started is the loop's to guard.
import { get, post } from "./api.js";
import { $, state } from "./ui.js";
import { DIRECTIONS, cap, num, planViolationWords } from "./words.js";

let checking = null;

/// Re-reads the run's patient and checks its prepared plan against the patient's limits now;
/// `render` redraws the Run tab. Overlapping calls share one check.
export function checkRunFit(render) {
  const run = state.run;
  if (!run || run.state !== "created" || run.kind !== "therapy" || !run.patient) return Promise.resolve();
  if (checking) return checking;
  checking = (async () => {
    try {
      const [patient, preview] = await Promise.all([
        get(`/patients/${run.patient.id}`),
        post("/plans/preview", { plan: run.plan, patient_id: run.patient.id }),
      ]);
      if (state.run !== run) return;
      run.patient = patient;
      run.misfit = preview.violations.length ? misfitWords(run, patient, preview.violations) : null;
      render();
    } catch { /* the next check, or Start's own refusal, says it */ } finally {
      checking = null;
    }
  })();
  return checking;
}

/// Why the plan no longer fits: each direction's new limit against the plan's angle, else the
/// server's violations in words.
function misfitWords(run, patient, violations) {
  const [pos, neg] = DIRECTIONS[run.motion];
  const plan = run.plan, rom = patient.rom_limits_deg;
  const reasons = [];
  for (const [dir, angle] of [[pos, plan.amplitude_deg], [neg, plan.amplitude_neg_deg ?? plan.amplitude_deg]]) {
    if (violations.some((v) => v.limit === dir))
      reasons.push(`${dir} is now limited to ${num(rom[dir])}°, and the plan goes to ${num(angle)}°`);
  }
  const others = violations.filter((v) => v.limit !== pos && v.limit !== neg).map(planViolationWords);
  return `This session no longer fits ${patient.pseudonym}'s limits: ${cap([...reasons, ...others].join("; "))}. ` +
    "Prepare a new plan on the Plan tab.";
}

/// The Run tab's line about the fit (empty while it fits).
export function renderRunFit() {
  const run = state.run;
  const words = run?.state === "created" ? run.misfit : null;
  $("#run-fit").textContent = words || "";
  $("#run-fit").hidden = !words;
}
