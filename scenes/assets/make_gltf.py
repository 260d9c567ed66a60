#!/usr/bin/env python3
"""Writes scenes/assets/gltf_room.gltf and gltf_room.bin: a small glTF 2.0
scene (a checkered floor, a mirror cube, a red box, a glowing lamp, a
perspective camera and a KHR_lights_punctual sun) for scenes/gltf.toml.

Its meshes are cubeflect's built-in cube and plane, vertex for vertex
(src/scene/mesh.rs), placed by node transforms, so that tests/gltf.rs can
compare it with the same scene written in TOML. Run from anywhere:
    python3 scenes/assets/make_gltf.py
"""
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def norm(v):
    l = math.sqrt(sum(c * c for c in v))
    return [c / l for c in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def cube():
    """Mesh::cube: per axis and sign a face of 4 vertices, CCW from outside."""
    pos, nrm, uv, idx = [], [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = sign
            helper = [0.0, 0.0, 1.0] if axis == 1 else [0.0, 1.0, 0.0]
            t = norm(cross(helper, n))
            b = cross(n, t)
            base = len(pos)
            for du, dv in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):
                pos.append([n[k] + t[k] * du + b[k] * dv for k in range(3)])
                nrm.append(n)
                uv.append([(du + 1.0) * 0.5, (1.0 - dv) * 0.5])
            idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, uv, idx


def plane():
    """Mesh::plane: 2x2 in XZ at y = 0, facing +Y."""
    pos = [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]
    uv = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]
    return pos, [[0.0, 1.0, 0.0]] * 4, uv, [0, 1, 2, 0, 2, 3]


def quat_of_basis(x, y, z):
    """The unit quaternion (x, y, z, w) of the rotation whose columns are x, y, z."""
    m = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        return [0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
    if m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        return [(m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
    s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
    return [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s]


def looking(forward, up):
    """A node rotation whose -Z is `forward` and whose +Y is as near `up` as it can be."""
    f = norm(forward)
    right = norm(cross(f, up))
    u = cross(right, f)
    return quat_of_basis(right, u, [-c for c in f])


def main():
    blob = bytearray()
    views, accessors = [], []

    def add(data, fmt, count, ctype, kind, target, minmax=None):
        while len(blob) % 4:
            blob.append(0)
        offset = len(blob)
        for item in data:
            blob.extend(struct.pack(fmt, *item) if isinstance(item, list) else struct.pack(fmt, item))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob) - offset, "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": count, "type": kind}
        if minmax:
            acc["min"], acc["max"] = minmax
        accessors.append(acc)
        return len(accessors) - 1

    meshes = []
    for name, (pos, nrm, uv, idx) in (("cube", cube()), ("plane", plane())):
        lo = [min(p[k] for p in pos) for k in range(3)]
        hi = [max(p[k] for p in pos) for k in range(3)]
        a_pos = add(pos, "<3f", len(pos), 5126, "VEC3", 34962, (lo, hi))
        a_nrm = add(nrm, "<3f", len(nrm), 5126, "VEC3", 34962)
        a_uv = add(uv, "<2f", len(uv), 5126, "VEC2", 34962)
        a_idx = add(idx, "<H", len(idx), 5123, "SCALAR", 34963)
        meshes.append((name, a_pos, a_nrm, a_uv, a_idx))

    def mesh(name, material):
        _, p, n, t, i = next(m for m in meshes if m[0] == name)
        return {
            "name": name,
            "primitives": [{"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": t}, "indices": i, "material": material}],
        }

    materials = [
        {"name": "checker floor", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}},
        {"name": "steel", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
        {"name": "red paint", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.1, 0.1, 1.0], "metallicFactor": 0.0}},
        {"name": "lamp", "emissiveFactor": [1.0, 0.7, 0.3], "pbrMetallicRoughness": {"metallicFactor": 0.0}},
    ]
    eye, target = [0.0, 2.2, 6.5], [0.0, 0.8, 0.0]
    sun = norm([-0.4, -1.0, -0.3])
    doc = {
        "asset": {"version": "2.0", "generator": "cubeflect scenes/assets/make_gltf.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 1.5}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4, 5]}],
        "nodes": [
            {"name": "floor", "mesh": 0, "scale": [4.0, 1.0, 4.0]},
            {"name": "mirror cube", "mesh": 1, "translation": [0.0, 1.0, 0.0], "scale": [0.8, 0.8, 0.8]},
            {"name": "red box", "mesh": 2, "translation": [-2.2, 0.5, -0.5], "scale": [0.5, 0.5, 0.5]},
            {"name": "lamp", "mesh": 3, "translation": [2.0, 0.4, 0.8], "scale": [0.3, 0.4, 0.3]},
            {"name": "camera", "camera": 0, "translation": eye, "rotation": looking([target[k] - eye[k] for k in range(3)], [0.0, 1.0, 0.0])},
            {"name": "sun", "rotation": looking(sun, [0.0, 0.0, 1.0]), "extensions": {"KHR_lights_punctual": {"light": 0}}},
        ],
        "meshes": [mesh("plane", 0), mesh("cube", 1), mesh("cube", 2), mesh("cube", 3)],
        "materials": materials,
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
        "images": [{"uri": "checker.png"}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": math.radians(45.0), "aspectRatio": 4.0 / 3.0, "znear": 0.1}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": "gltf_room.bin", "byteLength": len(blob)}],
    }
    with open(os.path.join(HERE, "gltf_room.bin"), "wb") as f:
        f.write(blob)
    with open(os.path.join(HERE, "gltf_room.gltf"), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print("sun direction", sun)


if __name__ == "__main__":
    main()
