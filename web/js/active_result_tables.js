// An active session's results per mode in words (GET /sessions/{id}'s active_results and
// active_summary): the table of its contractions, strokes, repetitions or directions, with the
// columns a therapist reads for that mode, and the line under it that sums the session up
// (docs/training-modes.md, each mode's results). active_results.js lays them out.
import { tableRow } from "./ui.js";
import { DIRECTIONS, angleWords, cap, num } from "./words.js";
import { peakWords, pushWords, ratioWords } from "./active_words.js";
import { SHARE_NOT_MEASURABLE } from "./active_share.js";

const pct = (share) => (Number.isFinite(share) ? `${num(100 * share, 0)} %` : "—");
const sum = (rows, key) => rows.reduce((a, r) => a + (r[key] || 0), 0);

/// A stroke's measured speed beside the settings' prediction; none where the virtual dynamics
/// were never steady (the stroke spent its time accelerating, braking or at the speed bound).
const steadyWords = (r) => (!r.mean_speed_deg_s && !r.predicted_speed_deg_s ? "— (no steady part)"
  : `${num(Math.abs(r.mean_speed_deg_s))} °/s (${num(Math.abs(r.predicted_speed_deg_s))} °/s)`);

/// Per mode: the columns and a row's cells.
const COLUMNS = {
  isometric: {
    head: ["#", "Pushing towards", "Peak", "Time to peak", "Angle held", "Mean"],
    row: (r, m) => [String(r.index + 1), pushWords(m, r.sign), peakWords(r), `${num(r.time_to_peak_s, 2)} s`, `${num(r.angle_deg)}°`, `${num(r.mean_nm)} N·m`],
  },
  isokinetic: {
    head: ["#", "Pushing towards", "Peak", "At", "Work", "Mean power"],
    row: (r, m) => [String(r.index + 1), `${pushWords(m, r.contraction === "concentric" ? r.sign : -r.sign)} (${r.contraction})`, peakWords(r),
      `${num(r.peak_angle_deg)}°`, `${num(r.work_j)} J`, `${num(r.mean_power_w)} W`],
  },
  isotonic: {
    head: ["#", "Moving towards", "Peak push", "Furthest reached", "Work", "Speed: measured (predicted)"],
    row: (r, m) => [String(r.index + 1), pushWords(m, r.sign), peakWords(r), angleWords(m, r.furthest_deg), `${num(r.work_j)} J`,
      steadyWords(r)],
  },
  assist_as_needed: {
    head: ["Repetition", "Patient's share", "Patient's work", "Robot's work", "Off the plan (typical / most)", "Help: spring least – most"],
    row: (r, m, s) => [String(r.index + 1), s.share_measurable === false ? "not measurable" : pct(r.patient_share), `${num(r.patient_work_j, 2)} J`, `${num(r.robot_work_j, 2)} J`,
      `${num(r.tracking_rms_deg)}° / ${num(r.tracking_max_deg)}°`, `${num(r.stiffness_min_nm_rad, 0)} – ${num(r.stiffness_max_nm_rad, 0)} N·m/rad`],
  },
  active_rom: {
    head: ["Direction", "Reached actively", "Passive range", "Active ÷ passive", "Peak push"],
    row: (r, m) => [cap(pushWords(m, r.sign)), `${num(r.active_rom_deg)}°`, `${num(r.passive_rom_deg)}°`,
      r.passive_rom_deg > 0 ? pct(r.active_rom_deg / r.passive_rom_deg) : "—", peakWords(r)],
  },
};

function th(text) {
  const e = document.createElement("th");
  e.textContent = text;
  return e;
}

/// The results' table of stored session `s`.
export function resultTable(s) {
  const cols = COLUMNS[s.active.mode] || COLUMNS.isokinetic;
  const table = document.createElement("table");
  table.className = "table";
  table.dataset.testid = "active-results";
  const head = document.createElement("tr");
  head.append(...cols.head.map(th));
  table.createTHead().appendChild(head);
  const body = table.createTBody();
  for (const r of s.active_results) body.appendChild(tableRow(cols.row(r, s.active.motion, s)));
  if (!s.active_results.length) {
    const tr = tableRow(["No result: the session ended before the first was complete."]);
    tr.firstChild.colSpan = cols.head.length;
    body.appendChild(tr);
  }
  return table;
}

/// The session in one line under the table.
export function summaryWords(s) {
  const motion = s.active.motion, [pos, neg] = DIRECTIONS[motion];
  const rs = s.active_results, sm = s.active_summary;
  const side = (sign) => rs.filter((r) => r.sign === sign);
  if (!rs.length) return "";
  switch (s.active.mode) {
    case "isotonic": {
      // The furthest each way: a stroke back from one end may stop short of neutral.
      const n = (k) => `${k} stroke${k === 1 ? "" : "s"}`;
      const far = (sign) => (side(sign).length ? ` (the furthest ended at ${angleWords(motion, sign * Math.max(...side(sign).map((r) => sign * r.furthest_deg)))})` : "");
      return `${n(side(1).length)} towards ${pos}${far(1)} · ${n(side(-1).length)} towards ${neg}${far(-1)} · work ${num(sum(rs, "work_j"))} J`;
    }
    case "assist_as_needed": {
      const patient = sum(rs, "patient_work_j"), robot = sum(rs, "robot_work_j");
      const share = s.share_measurable === false ? `${SHARE_NOT_MEASURABLE} (assess the ankle first)`
        : `${patient + robot > 0 ? pct(patient / (patient + robot)) : "—"} (${num(patient, 2)} J of ${num(patient + robot, 2)} J)`;
      return `Patient's share of the work over the session: ${share} · furthest off the plan ${num(Math.max(0, ...rs.map((r) => r.tracking_max_deg)))}°`;
    }
    case "active_rom": {
      const one = (sign, name) => {
        const r = side(sign)[0];
        return r ? `${name} ${num(r.active_rom_deg)}° of ${num(r.passive_rom_deg)}° passive` : `${name} not tried`;
      };
      return `Active range: ${one(1, pos)} · ${one(-1, neg)}`;
    }
    default:
      return `Best ${pos}: ${sm.positive.count ? `${num(sm.positive.best_peak_nm)} N·m` : "—"} · ` +
        `best ${neg}: ${sm.negative.count ? `${num(sm.negative.best_peak_nm)} N·m` : "—"} · ${ratioWords(motion, sm)}`;
  }
}

/// Why the robot ended an admittance mode itself, in words, or "".
export function passivityWords(s) {
  const r = s.active_results.find((x) => x.passivity_stop);
  return r ? "The robot stopped this exercise itself and returned the foot to neutral: the motion began to shake " +
    "(its energy check). Try a heavier or more damped setting (Advanced)." : "";
}
