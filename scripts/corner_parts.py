#!/usr/bin/env python3
"""Writes scenes/corner.toml with its mirror split into its flat faces, one
mirror object (and OBJ file) per face, into the folder given (default
/tmp/corner_parts): each face is flat, so each gets a planar probe. The
README's measurement of "a planar probe per flat part" (issue 21) benches
it against scenes/corner.toml:
    python3 scripts/corner_parts.py /tmp/corner_parts
    cubeflect bench scenes/corner.toml /tmp/corner_parts/corner_parts.toml \\
        --width 160 --height 120 --ssaa 4 --spp 64 --cube-sizes 256 \\
        --bounces 8 --strategies multiview --frames 3 --warmup 1
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "/tmp/corner_parts"
    os.makedirs(out, exist_ok=True)
    lines = open(os.path.join(ROOT, "scenes/assets/corner.obj")).read().split("\n")
    verts = [l for l in lines if l.startswith("v ")]
    norms = [l for l in lines if l.startswith("vn ")]
    faces = [l for l in lines if l.startswith("f ")]
    for i, face in enumerate(faces):
        corners = [c.split("//") for c in face.split()[1:]]
        obj = ["# face %d of scenes/assets/corner.obj" % i]
        obj += [verts[int(v) - 1] for v, _ in corners]
        obj.append(norms[int(corners[0][1]) - 1])
        obj.append("f " + " ".join("%d//1" % (k + 1) for k in range(len(corners))))
        with open(os.path.join(out, "part%02d.obj" % i), "w") as f:
            f.write("\n".join(obj) + "\n")
    scene = open(os.path.join(ROOT, "scenes/corner.toml")).read()
    head, tail = scene.split('[[object]]\nname = "corner"\n')
    block, rest = tail.split("[[object]]", 1)
    # The corner's placement and material, as the scene gives them.
    keep = "".join(l + "\n" for l in block.strip().split("\n") if not l.startswith("mesh"))
    parts = ""
    for i in range(len(faces)):
        parts += '[[object]]\nname = "corner face %d"\nmesh = "part%02d.obj"\n%s\n' % (i, i, keep)
    text = head + parts + "[[object]]" + rest
    text = text.replace('"assets/', '"%s/' % os.path.join(ROOT, "scenes/assets"))
    with open(os.path.join(out, "corner_parts.toml"), "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
