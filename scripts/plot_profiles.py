#!/usr/bin/env python3
"""Plots the five profiles of the paper preset and writes their metrics table.

Runs build/bin/ankle-plan (build first: scripts/build.sh), writes
docs/img/profiles_{angle,speed,accel}.svg and replaces the table between the
metrics-table markers in docs/planning.md. Standard library only.
"""
import csv
import io
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
PLAN = ROOT / "build" / "bin" / "ankle-plan"
PROFILES = ["trapezoid", "blended", "sine", "scurve", "minjerk"]
COLOURS = {"trapezoid": "#d62728", "blended": "#1f77b4", "sine": "#7f7f7f",
           "scurve": "#2ca02c", "minjerk": "#9467bd"}


def run(*args):
    return subprocess.run([str(PLAN), *args], check=True, capture_output=True, text=True).stdout


def series(profile):
    text = run("trajectory", "--preset", "paper", "--profile", profile, "--format", "csv",
               "--rate-hz", "50")
    rows = list(csv.DictReader(io.StringIO(text)))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def svg_plot(path, title, ylabel, column, data):
    w, h, left, right, top, bottom = 760, 320, 60, 130, 30, 40
    xs = [x for d in data.values() for x in d["t_s"]]
    ys = [y for d in data.values() for y in d[column]]
    x0, x1 = 0.0, max(xs)
    y0, y1 = min(ys), max(ys)
    pad = 0.05 * (y1 - y0 or 1.0)
    y0, y1 = y0 - pad, y1 + pad
    sx = lambda x: left + (x - x0) / (x1 - x0) * (w - left - right)
    sy = lambda y: top + (y1 - y) / (y1 - y0) * (h - top - bottom)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{left}" y="18" font-size="14">{title}</text>']
    for i in range(6):  # grid and tick labels
        yv = y0 + (y1 - y0) * i / 5
        out.append(f'<line x1="{left}" x2="{w - right}" y1="{sy(yv):.1f}" y2="{sy(yv):.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{sy(yv) + 4:.1f}" text-anchor="end">{yv:.2f}</text>')
    for t in range(0, int(x1) + 1, 4):
        out.append(f'<line x1="{sx(t):.1f}" x2="{sx(t):.1f}" y1="{top}" y2="{h - bottom}" stroke="#eee"/>')
        out.append(f'<text x="{sx(t):.1f}" y="{h - bottom + 16}" text-anchor="middle">{t}</text>')
    out.append(f'<text x="{(w - right + left) / 2}" y="{h - 6}" text-anchor="middle">t (s)</text>')
    out.append(f'<text x="14" y="{(h - bottom + top) / 2}" transform="rotate(-90 14 '
               f'{(h - bottom + top) / 2})" text-anchor="middle">{ylabel}</text>')
    for i, (name, d) in enumerate(data.items()):
        pts = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in zip(d["t_s"], d[column]))
        out.append(f'<polyline fill="none" stroke="{COLOURS[name]}" stroke-width="1.6" points="{pts}"/>')
        ly = top + 16 * i + 8
        out.append(f'<line x1="{w - right + 10}" x2="{w - right + 30}" y1="{ly}" y2="{ly}" '
                   f'stroke="{COLOURS[name]}" stroke-width="2"/>')
        out.append(f'<text x="{w - right + 36}" y="{ly + 4}">{name}</text>')
    out.append("</svg>")
    path.write_text("\n".join(out) + "\n")


def metrics_table():
    head = ("| profile | duration (s) | constant-speed fraction | peak accel (°/s²) | "
            "peak jerk (°/s³) | SPARC (per excursion) | LDLJ | fluctuations | ankle misalignment (mm) |\n"
            "|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for p in PROFILES:
        m = json.loads(run("metrics", "--preset", "paper", "--profile", p))
        rows.append(f"| `{p}` | {m['duration_s']:.2f} | {m['constant_speed_fraction']:.4f} | "
                    f"{m['peak_accel_deg_s2']:.3f} | {m['peak_jerk_deg_s3']:.3g} | "
                    f"{m['sparc'][0]:.4f} | {m['ldlj'][0]:.3f} | {m['fluctuations']} | "
                    f"{m['ankle_misalignment_mm']:.2f} |")
    return head + "\n".join(rows) + "\n"


def main():
    if not PLAN.exists():
        sys.exit(f"{PLAN} missing: run scripts/build.sh first")
    data = {p: series(p) for p in PROFILES}
    img = ROOT / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    svg_plot(img / "profiles_angle.svg", "Angle, paper preset (θ = 25.78°, ω_m = 5.16 °/s, T_1 = 2 s)",
             "angle (°)", "angle_deg", data)
    svg_plot(img / "profiles_speed.svg", "Angular speed", "ω (°/s)", "omega_deg_s", data)
    svg_plot(img / "profiles_accel.svg", "Angular acceleration", "a (°/s²)", "accel_deg_s2", data)
    doc = ROOT / "docs" / "planning.md"
    text = doc.read_text()
    begin, end = "<!-- metrics-table:begin -->\n", "<!-- metrics-table:end -->"
    a, b = text.index(begin) + len(begin), text.index(end)
    doc.write_text(text[:a] + metrics_table() + text[b:])
    print("wrote docs/img/profiles_*.svg and the table in docs/planning.md")


if __name__ == "__main__":
    main()
