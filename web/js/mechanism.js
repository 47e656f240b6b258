// The mechanism in its current pose, seen from the side: the fixed base, three legs whose
// length follows the actuators' displacements, the moving platform tilted by the measured
// angle, and the foot strapped on it. A sketch for orientation, not a scale drawing.
const NS = "http://www.w3.org/2000/svg";

function el(name, attrs, parent) {
  const e = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}

export class Mechanism {
  constructor(svg) {
    this.svg = svg;
    el("rect", { x: -150, y: 190, width: 300, height: 14, rx: 3, fill: "#4a5560" }, svg);
    this.legs = [0, 1, 2].map((i) => ({
      line: el("line", { stroke: "#0b5cad", "stroke-width": 10, "stroke-linecap": "round" }, svg),
      label: el("text", { "font-size": 12, fill: "#111820", "text-anchor": "middle" }, svg),
      baseX: [-110, 0, 110][i],
    }));
    this.platform = el("g", {}, svg);
    el("rect", { x: -125, y: -6, width: 250, height: 12, rx: 4, fill: "#111820" }, this.platform);
    el("path", { d: "M -95 -6 L 70 -6 Q 95 -8 90 -30 L 20 -40 L -30 -120 L -75 -120 L -85 -40 Z",
                 fill: "#d9b38c", stroke: "#6b4a2b", "stroke-width": 2 }, this.platform);
    el("rect", { x: -40, y: -55, width: 60, height: 10, fill: "#a35a00", "data-strap": "" }, this.platform);
    this.strap = this.platform.lastChild;
    this.angleText = el("text", { x: 0, y: 0, "font-size": 16, "font-weight": 700, "text-anchor": "middle" }, svg);
    this.update({ angleDeg: 0, displacementMm: [0, 0, 0], forceN: [0, 0, 0], strapClosed: false });
  }

  update({ angleDeg, displacementMm, forceN, strapClosed }) {
    const height = 120;
    const a = (-angleDeg * Math.PI) / 180;
    const cx = 0, cy = 190 - height - (displacementMm[1] || 0) * 0.5;
    this.platform.setAttribute("transform", `translate(${cx} ${cy}) rotate(${(a * 180) / Math.PI})`);
    this.legs.forEach((leg, i) => {
      const px = cx + leg.baseX * Math.cos(a);
      const py = cy + leg.baseX * Math.sin(a) + 6;
      leg.line.setAttribute("x1", leg.baseX);
      leg.line.setAttribute("y1", 190);
      leg.line.setAttribute("x2", px);
      leg.line.setAttribute("y2", py);
      leg.label.setAttribute("x", (leg.baseX + px) / 2 + 18);
      leg.label.setAttribute("y", (190 + py) / 2);
      leg.label.textContent = `${(displacementMm[i] ?? 0).toFixed(1)} mm · ${(forceN[i] ?? 0).toFixed(0)} N`;
    });
    this.strap.setAttribute("fill", strapClosed ? "#17733a" : "#b3001b");
    this.angleText.setAttribute("y", 12);
    this.angleText.textContent = `${angleDeg.toFixed(1)}°`;
  }
}
