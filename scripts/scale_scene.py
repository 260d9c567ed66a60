#!/usr/bin/env python3
"""Writes one scene of the scaling family: scenes/room.toml with K unlit
balls (the built-in sphere, 16128 triangles each at full detail) on a grid
along the walls and under the ceiling, and M mirror balls (the room's own
first). The balls stand clear of the camera and of every mirror.

    python3 scripts/scale_scene.py --balls 87 --mirrors 1 --out /tmp/room_1400k.toml

The output refers to the room's assets by absolute path, so it may be
written anywhere."""

import argparse
import math
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--balls", type=int, required=True, help="unlit balls to add (K)")
    ap.add_argument("--mirrors", type=int, default=1, help="mirror balls in all (M, at least 1)")
    ap.add_argument("--out", required=True, help="the scene file to write")
    a = ap.parse_args()
    if a.balls < 0 or a.mirrors < 1:
        ap.error("--balls must be >= 0 and --mirrors >= 1")
    room = (ROOT / "scenes/room.toml").read_text()
    room = room.replace('"assets/', '"%s/' % (ROOT / "scenes/assets").as_posix())
    out = [room.rstrip(), ""]
    # Mirrors after the first: a ring of smaller balls at radius 2.6.
    for m in range(1, a.mirrors):
        t = 2.0 * math.pi * m / a.mirrors
        out += [
            "[[object]]",
            f'name = "mirror {m}"',
            'mesh = "sphere"',
            f"translate = [{2.6 * math.cos(t):.4f}, 0.45, {2.6 * math.sin(t):.4f}]",
            "scale = 0.35",
            'material = { kind = "mirror", tint = [0.9, 0.92, 0.95] }',
            "",
        ]
    # Balls: rows along the four walls at three heights, then under the
    # ceiling, 0.6 apart, as many as asked.
    spots = []
    for y in (0.35, 1.25, 2.15):
        for s in range(15):
            u = -4.2 + 0.6 * s
            spots += [(u, y, -4.4), (4.4, y, u), (-u, y, 4.4), (-4.4, y, -u)]
    for i in range(-6, 7):
        for j in range(-6, 7):
            spots.append((0.6 * i, 2.7, 0.6 * j))
    if a.balls > len(spots):
        ap.error(f"at most {len(spots)} balls fit")
    for k in range(a.balls):
        x, y, z = spots[k]
        hue = k * 0.618034 % 1.0
        r, g, b = (0.5 + 0.45 * math.cos(2 * math.pi * (hue + o)) for o in (0.0, 1 / 3, 2 / 3))
        out += [
            "[[object]]",
            f'name = "ball {k}"',
            'mesh = "sphere"',
            f"translate = [{x:.3f}, {y:.3f}, {z:.3f}]",
            "scale = 0.22",
            f'material = {{ kind = "unlit", color = [{r:.3f}, {g:.3f}, {b:.3f}] }}',
            "",
        ]
    pathlib.Path(a.out).write_text("\n".join(out))


if __name__ == "__main__":
    main()
