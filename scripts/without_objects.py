#!/usr/bin/env python3
"""Writes a scene file with the named objects left out, its asset paths made
absolute so that the copy can live anywhere. The README's split of issue 21's
`box` error (what the self trace removes, and what the proxy box misplaces)
benches the concave scenes without what stands beside their mirrors:
    python3 scripts/without_objects.py scenes/corner.toml /tmp/corner_empty.toml \\
        "yellow ball" "red box"
    python3 scripts/without_objects.py scenes/torus.toml /tmp/torus_empty.toml \\
        "green ball" "red box"
    cubeflect bench /tmp/torus_empty.toml /tmp/corner_empty.toml --width 160 \\
        --height 120 --ssaa 4 --spp 256 --cube-sizes 256 --bounces 8 \\
        --frames 3 --warmup 1 --no-self
"""
import os
import re
import sys


def main():
    if len(sys.argv) < 4:
        sys.exit("usage: without_objects.py SCENE OUT NAME...")
    scene, out, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    base = os.path.dirname(os.path.abspath(scene))
    text = open(scene).read()
    blocks = text.split("[[object]]")
    kept = [blocks[0]]
    found = set()
    for block in blocks[1:]:
        m = re.search(r'^name = "([^"]*)"', block, re.M)
        if m and m.group(1) in names:
            found.add(m.group(1))
        else:
            kept.append(block)
    missing = [n for n in names if n not in found]
    if missing:
        sys.exit("%s: no object named %s" % (scene, ", ".join(repr(n) for n in missing)))
    text = "[[object]]".join(kept)
    # Meshes and textures named by a path (not "plane", "sphere", "cube").
    text = re.sub(
        r'(mesh|texture) = "([^"]*[./][^"]*)"',
        lambda m: '%s = "%s"' % (m.group(1), os.path.join(base, m.group(2))),
        text,
    )
    with open(out, "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
