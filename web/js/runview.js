// The Run tab's live view: the angle, speed, displacement and force plots on the session's own
// time axis, with the running session's limits, the mechanism drawing and the large angle
// readout (and, for a range assessment, assessview.js's resistance plot). Fed with each
// telemetry sample by app.js.
import { assessTelemetry } from "./assessview.js";
import { LiveChart } from "./charts.js";
import { Mechanism, mechanismGeometry } from "./mechanism.js";
import { $, state } from "./ui.js";
import { AXIS, DIRECTIONS, angleWords, num } from "./words.js";

let charts = null, mechanism = null, origin = null;
function runLimits() {
  const p = state.run?.patient;
  if (!p) return [];
  const [pos, neg] = DIRECTIONS[state.run.motion];
  const rom = p.rom_limits_deg;
  return [{ value: rom[pos], label: `${pos} ${num(rom[pos])}°` }, { value: -rom[neg], label: `${neg} ${num(rom[neg])}°` }];
}
export function setupLive() {
  if (charts) return;
  charts = {
    angle: new LiveChart($("#chart-angle"), { yLabel: "°", series: [{ label: "planned", dash: [6, 4] }, { label: "measured", color: "#b3001b" }], limits: runLimits }),
    speed: new LiveChart($("#chart-speed"), { yLabel: "°/s", series: [{ label: "planned", dash: [6, 4] }, { label: "measured", color: "#b3001b" }] }),
    disp: new LiveChart($("#chart-disp"), { yLabel: "mm", series: [{ label: "actuator 1" }, { label: "actuator 2" }, { label: "actuator 3" }] }),
    force: new LiveChart($("#chart-force"), {
      yLabel: "N", series: [{ label: "actuator 1" }, { label: "actuator 2" }, { label: "actuator 3" }],
      limits: () => {
        const f = state.run?.patient?.force_limit_n ?? state.limits?.force_limit_n;
        return f ? [{ value: f, label: `limit ${num(f, 0)} N` }, { value: -f, label: "" }] : [];
      },
    }),
  };
  mechanism = new Mechanism($("#mechanism"));
}
export function resetLive() {
  origin = null;
  if (charts) for (const k of ["angle", "speed", "disp", "force"]) charts[k].clear();
}

/// A stale link greys the plots.
export function setLiveStale(stale) {
  if (charts) for (const k of ["angle", "speed", "disp", "force"]) charts[k].setStale(stale);
}

/// One sample: `ofRun` when it belongs to the session the Run tab shows.
export function plotTelemetry(t, run, ofRun) {
  // The session's own time axis: seconds since it started (else since this page's first sample).
  if (origin === null) origin = ofRun && run.startedLoopT != null ? run.startedLoopT : t.t_s;
  const x = t.t_s - origin;
  const motion = run?.motion || "plantarflexion_dorsiflexion";
  const a = AXIS[motion];
  // Legs not homed yet (incremental encoders since power-on): the pose and the lengths are made
  // up, not the foot's, so the plots leave a gap and the drawing says so; forces are measured.
  const unknown = state.device?.homing_needed === true;
  const known = (v) => (unknown ? null : v);
  charts.angle.push(x, [known(t.planned_pose_deg[a]), known(t.measured_pose_deg[a])]);
  charts.speed.push(x, [known(t.planned_rate_deg_s[a]), known(t.measured_rate_deg_s[a])]);
  charts.disp.push(x, t.displacement_mm.map(known));
  charts.force.push(x, t.force_n);
  mechanism.update({ poseDeg: t.measured_pose_deg, rateDegS: t.measured_rate_deg_s, displacementMm: t.displacement_mm,
    forceN: t.force_n, strapClosed: t.strap_closed, poseKnown: !unknown });
  $("#mechanism").dataset.frames = String((Number($("#mechanism").dataset.frames) || 0) + 1);
  $("#angle-now").textContent = unknown ? "unknown" : angleWords(motion, t.measured_pose_deg[a]);
  $("#angle-target").textContent = unknown ? "not known until the legs are homed"
    : ofRun && t.state === "running" ? `planned now: ${angleWords(motion, t.planned_pose_deg[a])}` : "";
  if (ofRun && run.kind === "assessment") assessTelemetry(t, run, t.measured_pose_deg[a]);
}

/// For the browser tests (window.ankleUi): what the plots have received.
export const liveProbe = {
  livePoints: () => (charts ? charts.angle.points : 0),
  firstX: () => charts?.angle.cols[0][0],
  /// The angle plot's measured values since the page opened (null where the pose was unknown).
  measuredAngles: () => [...(charts?.angle.cols[2] ?? [])],
  angleSpread: () => {
    const m = charts?.angle.cols[2] ?? [];
    return m.length ? Math.max(...m) - Math.min(...m) : 0;
  },
  limits: () => runLimits().map((l) => l.value),
  /// The drawing's last sample and each view's drawn points; the same for any pose.
  mechanism: () => mechanism?.last ?? null,
  mechanismAt: (poseDeg) => ({ views: mechanismGeometry(poseDeg) }),
};
