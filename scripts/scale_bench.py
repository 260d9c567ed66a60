#!/usr/bin/env python3
"""Scaling, measured: GPU time per lookup against scene size. For each
scene of the family scripts/scale_scene.py writes (the room with K unlit
balls and M mirror balls), `cubeflect profile` renders --frames frames of
each lookup with a still probe (kept from frame to frame) and a moving one
(`--no-skip`: rendered again every frame), and `trace`; the settings of one
scene are run in turn, --reps times, so what is compared is interleaved.
Each figure is the median over frames 1.. of one run; the table gives min /
median / max over the runs. Writes a Markdown table, the JSON of every
figure, and an SVG plot (frame GPU ms against triangles, log-log).

    python3 scripts/scale_bench.py --balls 0,6,22,87 --mirrors 1 --out docs/scale
"""

import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
LOOKUPS = ["infinite", "distance", "hybrid"]


def profile(binary, scene, args, frames):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "p.json")
        cmd = [binary, "profile", scene, "--frames", str(frames), "--json", out] + args
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr}")
        j = json.load(open(out))
    later = j["frames"][1:]
    gpu = sorted(f["gpu_ms"] for f in later)
    tris = sorted(f["triangles"] for f in later)
    return gpu[len(gpu) // 2], tris[len(tris) // 2], j["device"]


def spread(v):
    v = sorted(v)
    return v[0], v[len(v) // 2], v[-1]


def svg(points, path):
    """points: {label: [(triangles, ms), ...]} on log-log axes."""
    w, h, m = 720, 440, 60
    xs = [x for p in points.values() for x, _ in p]
    ys = [y for p in points.values() for _, y in p]
    x0, x1 = math.log10(min(xs)), math.log10(max(xs))
    y0, y1 = math.log10(min(ys)), math.log10(max(ys))
    x1, y1 = max(x1, x0 + 1e-9), max(y1, y0 + 1e-9)
    X = lambda x: m + (math.log10(x) - x0) / (x1 - x0) * (w - 2 * m)
    Y = lambda y: h - m - (math.log10(y) - y0) / (y1 - y0) * (h - 2 * m)
    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<line x1="{m}" y1="{h - m}" x2="{w - m}" y2="{h - m}" stroke="black"/>',
           f'<line x1="{m}" y1="{m}" x2="{m}" y2="{h - m}" stroke="black"/>',
           f'<text x="{w / 2}" y="{h - 15}" text-anchor="middle">triangles (log)</text>',
           f'<text x="15" y="{h / 2}" transform="rotate(-90 15 {h / 2})" text-anchor="middle">frame GPU ms, median (log)</text>']
    for e in range(math.floor(x0), math.ceil(x1) + 1):
        if x0 - 1e-9 <= e <= x1 + 1e-9:
            out.append(f'<text x="{X(10 ** e):.1f}" y="{h - m + 16}" text-anchor="middle">1e{e}</text>')
    for e in range(math.floor(y0), math.ceil(y1) + 1):
        if y0 - 1e-9 <= e <= y1 + 1e-9:
            out.append(f'<text x="{m - 6}" y="{Y(10 ** e) + 4:.1f}" text-anchor="end">{10 ** e:g}</text>')
    for i, (label, p) in enumerate(sorted(points.items())):
        c = colours[i % len(colours)]
        p = sorted(p)
        out.append('<polyline fill="none" stroke="%s" stroke-width="2" points="%s"/>'
                   % (c, " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in p)))
        for x, y in p:
            out.append(f'<circle cx="{X(x):.1f}" cy="{Y(y):.1f}" r="3" fill="{c}"/>')
        out.append(f'<text x="{w - m + 4 - 150}" y="{m + 14 * i}" fill="{c}">{label}</text>')
    out.append("</svg>")
    pathlib.Path(path).write_text("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--balls", default="0,6,22,87", help="K values, comma separated")
    ap.add_argument("--mirrors", default="1", help="M values, comma separated")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--extra", default="", help="more flags for every profile (e.g. --no-lod)")
    ap.add_argument("--binary", default=os.environ.get("CUBEFLECT", "cubeflect"))
    ap.add_argument("--out", required=True, help="folder for scale.md, scale.json, scale.svg")
    a = ap.parse_args()
    if a.reps < 1 or a.frames < 2:
        ap.error("--reps must be >= 1 and --frames >= 2")
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = [(l, still) for l in LOOKUPS for still in (True, False)] + [("trace", True)]
    results, device = [], ""
    with tempfile.TemporaryDirectory() as d:
        for m in [int(x) for x in a.mirrors.split(",")]:
            for k in [int(x) for x in a.balls.split(",")]:
                scene = os.path.join(d, f"room_k{k}_m{m}.toml")
                subprocess.run([sys.executable, str(ROOT / "scripts/scale_scene.py"), "--balls", str(k),
                                "--mirrors", str(m), "--out", scene], check=True)
                runs = {s: [] for s in settings}
                full = None
                for _ in range(a.reps):
                    for lookup, still in settings:
                        args = ["--lookup", lookup, "--width", str(a.width), "--height", str(a.height)]
                        args += [] if still else ["--no-skip"]
                        args += a.extra.split()
                        ms, tris, device = profile(a.binary, scene, args, a.frames)
                        runs[(lookup, still)].append((ms, tris))
                if full is None:
                    _, full, _ = profile(a.binary, scene, ["--lookup", "trace", "--no-lod", "--width",
                                                           str(a.width), "--height", str(a.height)], 2)
                for (lookup, still), v in runs.items():
                    results.append({"balls": k, "mirrors": m, "triangles": full, "lookup": lookup,
                                    "probe": "still" if still else "moving",
                                    "gpu_ms": [x[0] for x in v], "drawn_triangles": v[0][1]})
                print(f"K={k} M={m}: {full} triangles", file=sys.stderr)
    (out / "scale.json").write_text(json.dumps({"device": device, "width": a.width, "height": a.height,
                                                "extra": a.extra, "rows": results}, indent=1) + "\n")
    lines = [f"device: {device}, {a.width}x{a.height}, flags: {a.extra or 'none'}; frame GPU ms min / median / max "
             f"over {a.reps} interleaved runs (each the median of frames 1..{a.frames - 1})", "",
             "| mirrors | triangles | " + " | ".join(f"{l}, still / moving" for l in LOOKUPS) + " | trace |",
             "|---|---|" + "---|" * (len(LOOKUPS) + 1)]
    keys = sorted({(r["mirrors"], r["triangles"]) for r in results})
    cell = lambda r: "%.0f / %.0f / %.0f" % spread(r["gpu_ms"])
    for m, t in keys:
        row = {(r["lookup"], r["probe"]): r for r in results if (r["mirrors"], r["triangles"]) == (m, t)}
        cells = [f"{cell(row[(l, 'still')])}; {cell(row[(l, 'moving')])}" for l in LOOKUPS]
        lines.append(f"| {m} | {t} | " + " | ".join(cells) + f" | {cell(row[('trace', 'still')])} |")
    (out / "scale.md").write_text("\n".join(lines) + "\n")
    points = {}
    for r in results:
        label = "trace" if r["lookup"] == "trace" else f"{r['lookup']} {r['probe']}"
        if len({x["mirrors"] for x in results}) > 1:
            label += f" M={r['mirrors']}"
        points.setdefault(label, []).append((r["triangles"], spread(r["gpu_ms"])[1]))
    svg(points, out / "scale.svg")
    print((out / "scale.md").read_text())


if __name__ == "__main__":
    main()
