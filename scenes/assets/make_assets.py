#!/usr/bin/env python3
"""Makes the shipped scene assets (PNG textures, environments, an OBJ model)
with the standard library alone, so they can be rebuilt and checked.
Run from this folder: python3 make_assets.py"""
import math
import struct
import zlib


def write_png(path, w, h, pixel):
    """pixel(x, y) -> (r, g, b) in 0..255, sRGB; row 0 is the top."""
    raw = bytearray()
    for y in range(h):
        raw.append(0)
        for x in range(w):
            raw.extend(bytes(pixel(x, y)))
    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def srgb(v):
    v = max(0.0, min(1.0, v))
    s = v * 12.92 if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055
    return int(s * 255 + 0.5)


def checker(x, y):
    a = ((x // 32) + (y // 32)) % 2
    return (230, 230, 225) if a else (60, 64, 72)


def sky_radiance(d):
    """A blue sky over a brown ground with a warm sun; linear RGB."""
    x, y, z = d
    sun = (0.35, 0.55, -0.76)
    n = math.sqrt(sum(c * c for c in sun))
    sun = tuple(c / n for c in sun)
    cos_sun = x * sun[0] + y * sun[1] + z * sun[2]
    if y >= 0:
        t = y ** 0.5
        col = [0.75 * (1 - t) + 0.12 * t, 0.82 * (1 - t) + 0.30 * t, 0.95 * (1 - t) + 0.75 * t]
    else:
        t = min(1.0, -y * 4)
        col = [0.32 * (1 - t) + 0.18 * t, 0.28 * (1 - t) + 0.14 * t, 0.24 * (1 - t) + 0.10 * t]
    glow = max(0.0, cos_sun) ** 64 * 0.8 + (1.0 if cos_sun > 0.9995 else 0.0)
    return [min(1.0, c + glow * w) for c, w in zip(col, (1.0, 0.85, 0.6))]


def equirect(x, y, w=512, h=256):
    u, v = (x + 0.5) / w, (y + 0.5) / h
    phi = (u - 0.5) * 2 * math.pi
    theta = v * math.pi
    d = (math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi))
    return tuple(srgb(c) for c in sky_radiance(d))


# Vulkan's face selection: direction for face texel (s, t) in [-1, 1].
FACES = {
    "px": lambda s, t: (1, -t, -s),
    "nx": lambda s, t: (-1, -t, s),
    "py": lambda s, t: (s, 1, t),
    "ny": lambda s, t: (s, -1, -t),
    "pz": lambda s, t: (s, -t, 1),
    "nz": lambda s, t: (-s, -t, -1),
}


def face_pixel(name, size):
    def px(x, y):
        s = (x + 0.5) / size * 2 - 1
        t = (y + 0.5) / size * 2 - 1
        d = FACES[name](s, t)
        n = math.sqrt(sum(c * c for c in d))
        # The same sky as sky.png: a render with either environment must match.
        return tuple(srgb(c) for c in sky_radiance(tuple(c / n for c in d)))
    return px


def torus_knot_obj(path, p=2, q=3, segments=160, sides=16, tube=0.28):
    """A (p, q) torus knot tube with normals and UVs, two models: knot and a base."""
    def curve(t):
        r = 1.0 + 0.45 * math.cos(q * t)
        return (r * math.cos(p * t), 0.45 * math.sin(q * t), r * math.sin(p * t))
    lines = ["# torus knot made by make_assets.py", "o knot"]
    verts, norms, uvs, faces = [], [], [], []
    for i in range(segments):
        t = 2 * math.pi * i / segments
        c = curve(t)
        c2 = curve(t + 1e-3)
        tan = [b - a for a, b in zip(c, c2)]
        tl = math.sqrt(sum(v * v for v in tan))
        tan = [v / tl for v in tan]
        up = (0.0, 1.0, 0.0)
        b = [tan[1] * up[2] - tan[2] * up[1], tan[2] * up[0] - tan[0] * up[2], tan[0] * up[1] - tan[1] * up[0]]
        bl = math.sqrt(sum(v * v for v in b))
        b = [v / bl for v in b]
        n = [b[1] * tan[2] - b[2] * tan[1], b[2] * tan[0] - b[0] * tan[2], b[0] * tan[1] - b[1] * tan[0]]
        for j in range(sides):
            a = 2 * math.pi * j / sides
            dirv = [math.cos(a) * nn + math.sin(a) * bb for nn, bb in zip(n, b)]
            verts.append([cc + tube * dv for cc, dv in zip(c, dirv)])
            norms.append(dirv)
            uvs.append((i / segments, j / sides))
    for i in range(segments):
        for j in range(sides):
            a = i * sides + j
            b2 = ((i + 1) % segments) * sides + j
            c = ((i + 1) % segments) * sides + (j + 1) % sides
            d = i * sides + (j + 1) % sides
            faces.append((a, d, c, b2))
    for v in verts:
        lines.append("v %.6f %.6f %.6f" % tuple(v))
    for vn in norms:
        lines.append("vn %.6f %.6f %.6f" % tuple(vn))
    for vt in uvs:
        lines.append("vt %.6f %.6f" % vt)
    lines.extend("f " + " ".join("%d/%d/%d" % (k + 1, k + 1, k + 1) for k in f) for f in faces)
    # A second model without normals or UVs: an octahedral base (normals computed on load).
    base = len(verts)
    lines.append("o base")
    for v in [(0, -0.9, 0), (1.2, -0.6, 0), (0, -0.6, 1.2), (-1.2, -0.6, 0), (0, -0.6, -1.2)]:
        lines.append("v %.6f %.6f %.6f" % v)
    for f in [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 1), (1, 4, 3, 2)]:
        lines.append("f " + " ".join(str(base + k + 1) for k in f))
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def write_obj(path, comment, verts, norms, faces):
    """faces: lists of (vertex, normal) index pairs, counter-clockwise seen from outside."""
    lines = ["# %s made by make_assets.py" % comment]
    lines.extend("v %.6f %.6f %.6f" % tuple(v) for v in verts)
    lines.extend("vn %.6f %.6f %.6f" % tuple(n) for n in norms)
    lines.extend("f " + " ".join("%d//%d" % (v + 1, n + 1) for v, n in f) for f in faces)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def torus_obj(path, major=0.75, minor=0.3, segments=64, sides=24):
    """A torus about the y axis with smooth normals: a concave mirror that sees itself."""
    verts, norms, faces = [], [], []
    for i in range(segments):
        t = 2 * math.pi * i / segments
        for j in range(sides):
            a = 2 * math.pi * j / sides
            n = (math.cos(a) * math.cos(t), math.sin(a), math.cos(a) * math.sin(t))
            r = major + minor * math.cos(a)
            verts.append((r * math.cos(t), minor * math.sin(a), r * math.sin(t)))
            norms.append(n)
    for i in range(segments):
        for j in range(sides):
            k = [i * sides + j, ((i + 1) % segments) * sides + j,
                 ((i + 1) % segments) * sides + (j + 1) % sides, i * sides + (j + 1) % sides]
            # Wound so that the face's normal agrees with the outward one.
            e1 = [b - a for a, b in zip(verts[k[0]], verts[k[1]])]
            e2 = [b - a for a, b in zip(verts[k[0]], verts[k[3]])]
            cross = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
            if sum(c * n for c, n in zip(cross, norms[k[0]])) < 0:
                k.reverse()
            faces.append([(v, v) for v in k])
    write_obj(path, "torus", verts, norms, faces)


def corner_obj(path, length=1.2, height=1.2, thickness=0.04):
    """Two thin mirror wings meeting at a right angle along the y axis, opening
    towards +z: one mesh (two closed boxes) whose wings see each other."""
    verts, norms, faces = [], [], []
    s = math.sqrt(0.5)
    for along in [(-s, 0.0, s), (s, 0.0, s)]:
        across = (along[2], 0.0, -along[0])  # in the xz plane, perpendicular to the wing
        up = (0.0, 1.0, 0.0)
        axes = [along, up, across]
        lo = [0.0, -height / 2, -thickness / 2]
        hi = [length, height / 2, thickness / 2]
        base = len(verts)
        for c in range(8):
            w = [hi[k] if c >> k & 1 else lo[k] for k in range(3)]
            verts.append(tuple(sum(w[k] * axes[k][d] for k in range(3)) for d in range(3)))
        for axis in range(3):
            for sign in (-1, 1):
                n = tuple(sign * axes[axis][d] for d in range(3))
                norms.append(n)
                bit = 1 << axis
                quad = [c for c in range(8) if (c & bit != 0) == (sign > 0)]
                # Order the face's four corners around its centre.
                centre = [sum(verts[base + c][d] for c in quad) / 4 for d in range(3)]
                u = axes[(axis + 1) % 3]
                v = axes[(axis + 2) % 3]
                def angle(c):
                    p = [verts[base + c][d] - centre[d] for d in range(3)]
                    return math.atan2(sum(p[d] * v[d] for d in range(3)), sum(p[d] * u[d] for d in range(3)))
                quad.sort(key=angle)
                e1 = [verts[base + quad[1]][d] - verts[base + quad[0]][d] for d in range(3)]
                e2 = [verts[base + quad[2]][d] - verts[base + quad[0]][d] for d in range(3)]
                cross = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
                if sum(cross[d] * n[d] for d in range(3)) < 0:
                    quad.reverse()
                faces.append([(base + c, len(norms) - 1) for c in quad])
    write_obj(path, "mirror corner", verts, norms, faces)


if __name__ == "__main__":
    write_png("checker.png", 256, 256, checker)
    write_png("sky.png", 512, 256, equirect)
    for name in FACES:
        write_png("sky_%s.png" % name, 128, 128, face_pixel(name, 128))
    torus_knot_obj("knot.obj")
    torus_obj("torus.obj")
    corner_obj("corner.obj")
