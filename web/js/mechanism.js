// The robot in its current pose, drawn from the kinematics' own frame (SPEC §2): base joints
// A_i, platform joints B_i turned by M = Rz(γ)·Ry(β)·Rx(α) about the spherical joint at
// P = (0, 0, H), and the foot strapped on the platform with its forefoot over B_1's side (−y),
// so that plantarflexion (+α) lowers the toes and B_1. Three views, each the one in which its
// axis tilts: the side (plantar/dorsiflexion, seen from −x), the front (inversion/eversion, seen
// from the toes) and the top (adduction/abduction, from above, toes towards the viewer). The
// default geometry: a sketch for orientation, to scale, not the calibrated device.
const NS = "http://www.w3.org/2000/svg";
const R = 200, r = 160, TWIST = -Math.PI / 3, H = 353;
const A = [0, 1, 2].map((i) => [R * Math.cos((i * 2 * Math.PI) / 3), R * Math.sin((i * 2 * Math.PI) / 3), 0]);
const B = [0, 1, 2].map((i) => [r * Math.cos((i * 2 * Math.PI) / 3 + TWIST), r * Math.sin((i * 2 * Math.PI) / 3 + TWIST), 0]);
// The foot in the platform frame (mm): sole on the plate, heel at +y, toes at −y, the ankle
// centre at (0, −45, 75) (SPEC §2's virtual ankle centre), the shank up from it.
const SIDE_OUTLINE = [[0, 75, 8], [0, -165, 8], [0, -170, 30], [0, -70, 75], [0, -20, 130], [0, -30, 300], [0, 40, 300], [0, 60, 120], [0, 80, 40]];
const FRONT_OUTLINE = [[-48, -150, 8], [48, -150, 8], [50, -150, 50], [28, -60, 110], [26, -20, 300], [-26, -20, 300], [-28, -60, 110], [-50, -150, 50]];
const TOP_OUTLINE = [[-30, 75, 8], [30, 75, 8], [46, -80, 8], [40, -150, 8], [0, -172, 8], [-40, -150, 8], [-46, -80, 8]];
const TOE = [0, -170, 12], HEEL = [0, 78, 12];
const PLATE = Array.from({ length: 24 }, (_, k) => [175 * Math.cos((k * Math.PI) / 12), 175 * Math.sin((k * Math.PI) / 12), 0]);

/// M·p + P for Z-Y-X Euler angles in degrees [α, β, γ].
function placer(poseDeg) {
  const [a, b, g] = poseDeg.map((v) => ((Number(v) || 0) * Math.PI) / 180);
  const [ca, sa, cb, sb, cg, sg] = [Math.cos(a), Math.sin(a), Math.cos(b), Math.sin(b), Math.cos(g), Math.sin(g)];
  const m = [
    [cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
    [sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
    [-sb, cb * sa, cb * ca],
  ];
  return ([x, y, z]) => [0, 1, 2].map((i) => m[i][0] * x + m[i][1] * y + m[i][2] * z + (i === 2 ? H : 0));
}

// Each view: where its panel sits, and how a base-frame point lands on the screen (y down).
const SCALE = 0.34, PANEL = 230, FLOOR = 250;
const VIEWS = {
  side: { x0: PANEL / 2, title: "Side · plantar/dorsiflexion", to: ([, y, z]) => [-y, -z] },
  front: { x0: PANEL * 1.5, title: "Front · inversion/eversion", to: ([x, , z]) => [x, -z] },
  top: { x0: PANEL * 2.5, title: "Top · adduction/abduction", to: ([x, y]) => [x, -y - 330] },
};
const screen = (view, p) => {
  const [u, v] = VIEWS[view].to(p);
  return [VIEWS[view].x0 + SCALE * u, FLOOR + SCALE * v];
};

/// Every drawn point of `poseDeg` in every view (screen coordinates), for drawing and tests.
export function mechanismGeometry(poseDeg) {
  const place = placer(poseDeg);
  const C = B.map(place);
  const out = {};
  for (const view of Object.keys(VIEWS)) {
    const s = (p) => screen(view, p);
    out[view] = {
      base: A.map(s), joints: C.map(s), plate: PLATE.map((p) => s(place(p))),
      foot: (view === "side" ? SIDE_OUTLINE : view === "front" ? FRONT_OUTLINE : TOP_OUTLINE).map((p) => s(place(p))),
      toe: s(place(TOE)), heel: s(place(HEEL)), centre: s([0, 0, H]),
      b1: s(C[0]), b2: s(C[1]), b3: s(C[2]),
    };
  }
  return out;
}

function el(name, attrs, parent) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}
const pts = (list) => list.map(([x, y]) => `${x.toFixed(1)},${y.toFixed(1)}`).join(" ");

export class Mechanism {
  constructor(svg) {
    this.svg = svg;
    svg.setAttribute("viewBox", `0 0 ${3 * PANEL} 280`);
    this.parts = {};
    for (const [view, v] of Object.entries(VIEWS)) {
      const g = el("g", { "data-view": view }, svg);
      el("text", { x: v.x0, y: 16, "font-size": 13, "text-anchor": "middle", fill: "#111820" }, g).textContent = v.title;
      if (view !== "top") el("rect", { x: v.x0 - 90, y: FLOOR, width: 180, height: 10, rx: 3, fill: "#4a5560" }, g);
      const p = {
        legs: [0, 1, 2].map(() => el("line", { stroke: "#0b5cad", "stroke-width": 6, "stroke-linecap": "round" }, g)),
        plate: el(view === "top" ? "polygon" : "polyline", { fill: view === "top" ? "#c9d3dc" : "none", stroke: "#111820", "stroke-width": view === "top" ? 2 : 5 }, g),
        foot: el("polygon", { fill: "#d9b38c", stroke: "#6b4a2b", "stroke-width": 2, "data-part": "foot" }, g),
        toe: el("circle", { r: 4, fill: "#6b4a2b", "data-part": "foot" }, g),
        labels: [0, 1, 2].map((i) => {
          const t = el("text", { "font-size": 11, "text-anchor": "middle", fill: "#111820" }, g);
          t.textContent = String(i + 1);
          return t;
        }),
      };
      this.parts[view] = p;
    }
    this.strap = el("rect", { width: 14, height: 26, fill: "#b3001b", "data-strap": "" }, svg);
    this.readout = el("text", { x: 3 * PANEL / 2, y: 276, "font-size": 12, "text-anchor": "middle", fill: "#111820" }, svg);
    this.last = null;
    this.update({ poseDeg: [0, 0, 0], rateDegS: [0, 0, 0], displacementMm: [0, 0, 0], forceN: [0, 0, 0], strapClosed: false });
  }

  /// `poseKnown` false (legs not homed since power-on): the drawing is greyed and says so, and the
  /// lengths are not shown, for a pose made up from unhomed encoders is not the foot's.
  update({ poseDeg, rateDegS, displacementMm, forceN, strapClosed, poseKnown = true }) {
    const geo = mechanismGeometry(poseDeg);
    this.svg.classList.toggle("pose-unknown", !poseKnown);
    this.svg.setAttribute("aria-label", poseKnown ? "The robot in its current pose: side, front and top view"
      : "The robot's pose is not known until the legs are homed");
    for (const [view, p] of Object.entries(this.parts)) {
      const v = geo[view];
      p.legs.forEach((line, i) => {
        line.setAttribute("x1", v.base[i][0]); line.setAttribute("y1", v.base[i][1]);
        line.setAttribute("x2", v.joints[i][0]); line.setAttribute("y2", v.joints[i][1]);
        p.labels[i].setAttribute("x", (v.base[i][0] + v.joints[i][0]) / 2 + 9);
        p.labels[i].setAttribute("y", (v.base[i][1] + v.joints[i][1]) / 2);
      });
      // Seen edge-on, the plate is the line between its outermost points on the screen.
      const byX = [...v.plate].sort((a, b) => a[0] - b[0]);
      p.plate.setAttribute("points", pts(view === "top" ? v.plate : [byX[0], byX[byX.length - 1]]));
      p.foot.setAttribute("points", pts(v.foot));
      p.toe.setAttribute("cx", v.toe[0]); p.toe.setAttribute("cy", v.toe[1]);
    }
    // The strap across the instep, in the side view.
    const [sx, sy] = geo.side.foot[3];
    this.strap.setAttribute("x", sx - 7); this.strap.setAttribute("y", sy - 4);
    this.strap.setAttribute("fill", strapClosed ? "#17733a" : "#b3001b");
    const force = (i) => `${(forceN?.[i] ?? 0).toFixed(0)} N`;
    this.readout.textContent = poseKnown
      ? (displacementMm || []).map((d, i) => `${i + 1}: ${(d ?? 0).toFixed(1)} mm · ${force(i)}`).join("   ")
      : `Pose not known until the legs are homed · ${[0, 1, 2].map((i) => `${i + 1}: ${force(i)}`).join("   ")}`;
    this.last = { poseKnown, sample: { pose_deg: [...poseDeg], rate_deg_s: [...(rateDegS || [0, 0, 0])], displacement_mm: [...(displacementMm || [])] }, views: geo };
  }
}
