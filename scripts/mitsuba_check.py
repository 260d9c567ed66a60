#!/usr/bin/env python3
"""An independent judge: a cubeflect scene rendered by Mitsuba 3's path
tracer, to score cubeflect's own reference (and any render) against.

Mitsuba traces the geometry, the camera, the mirrors and the pixel filter;
it shares no code with cubeflect. The conventions are made to match by
construction. cubeflect shades a lambert surface as
albedo * texture * (environment ambient + sum of lights * cos / d^2) with no
shadows, which no physical renderer does; that radiance depends on the point
alone, not on the view, so this script bakes it into a texture per surface
and gives the surface a black BSDF and an area emitter of that radiance.
What Mitsuba then computes is what a mirror shows of that shading: exactly
what the probe lookups and cubeflect's reference approximate.

Supported (anything else is refused, naming it): the built-in meshes plane,
cube and sphere, and OBJ files as mirrors (Mitsuba's own loader); lambert
(colour, texture), unlit (colour) and mirror (tint, roughness: GGX with
alpha = roughness^2; no Fresnel) materials; point and directional lights; a constant environment colour;
no motion; the default display. cubeflect culls back faces where Mitsuba's
surfaces are opaque from behind: a scene that shows a surface's back (a
plane seen from below, an open OBJ) differs there. The bake samples each
texture at 96 texels per scene unit (at most 2048 a side). The lambert ambient term is the environment
colour itself (cubeflect's SH ambient of a constant environment).

    python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba numpy
    /tmp/mi/bin/python scripts/mitsuba_check.py scenes/room.toml OUT_DIR \\
        [--width 160 --height 120 --spp 256]

writes OUT_DIR/mitsuba.exr (linear), OUT_DIR/mitsuba.png (clamped, sRGB,
as cubeflect's default display) and OUT_DIR/mirror_mask.png (white where a
pixel lies wholly on a mirror), for `cubeflect compare`. With `--cubeflect
BIN` it also renders the scene with BIN at the same size (each of
`--lookups` at `--ssaa`, and its reference at `--ref-spp`) and prints each
one's PSNR against Mitsuba's picture, over the image and inside the
mirrors (`cubeflect compare` on the 8-bit pictures).
"""
import json
import subprocess
import argparse
import math
import os
import sys
import tomllib

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")

# Bake resolutions (texels per scene unit, and the most per side).
TEXELS_PER_UNIT = 96
MAX_SIDE = 2048


def fail(path, message):
    sys.exit("%s: %s" % (path, message))


def euler_zyx(deg):
    """Rz * Ry * Rx for angles in degrees (cubeflect's object_to_world)."""
    x, y, z = (math.radians(a) for a in deg)
    rx = np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])
    ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    rz = np.array([[math.cos(z), -math.sin(z), 0], [math.sin(z), math.cos(z), 0], [0, 0, 1]])
    return rz @ ry @ rx


def object_matrix(o):
    scale = o.get("scale", 1.0)
    s = np.diag(scale if isinstance(scale, list) else [scale] * 3)
    m = np.eye(4)
    m[:3, :3] = euler_zyx(o.get("rotate", [0.0, 0.0, 0.0])) @ s
    m[:3, 3] = o.get("translate", [0.0, 0.0, 0.0])
    return m


def srgb_to_linear(c):
    c = c / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


class Texture:
    """An sRGB image sampled as cubeflect's traced rays sample it: bilinear
    on level 0, repeating, uv (0, 0) at the image's first row's first texel's
    corner."""

    def __init__(self, path):
        raw = np.array(mi.Bitmap(path))
        if raw.dtype != np.uint8 or raw.ndim != 3 or raw.shape[2] not in (3, 4):
            raise SystemExit("%s: only 8-bit RGB or RGBA images are supported" % path)
        self.texels = srgb_to_linear(raw[..., :3].astype(np.float64))
        self.h, self.w = self.texels.shape[:2]

    def sample(self, u, v):
        x = u * self.w - 0.5
        y = v * self.h - 0.5
        x0 = np.floor(x).astype(int)
        y0 = np.floor(y).astype(int)
        fx = (x - x0)[..., None]
        fy = (y - y0)[..., None]
        t = self.texels

        def at(i, j):
            return t[j % self.h, i % self.w]

        top = at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx
        bottom = at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx
        return top * (1 - fy) + bottom * fy


class Shading:
    """cubeflect's lambert (glsl/include/shading.glsl) at world points."""

    def __init__(self, scene, path):
        env = scene.get("environment", {})
        if set(env) - {"color"}:
            fail(path, "only a constant environment colour is supported, got %s" % sorted(env))
        self.ambient = np.array(env.get("color", [0.0, 0.0, 0.0]))
        self.lights = []
        for light in scene.get("light", []):
            rgb = np.array(light.get("color", [1.0, 1.0, 1.0])) * light.get("intensity", 1.0)
            kind = light.get("kind", "point")
            if kind == "point":
                self.lights.append(("point", np.array(light["position"], dtype=float), rgb))
            elif kind == "directional":
                d = np.array(light["direction"], dtype=float)
                self.lights.append(("directional", d / np.linalg.norm(d), rgb))
            else:
                fail(path, "light kind %r is not supported" % kind)

    def lambert(self, albedo, p, n):
        total = np.broadcast_to(self.ambient, p.shape).copy()
        for kind, x, rgb in self.lights:
            if kind == "directional":
                total += rgb * np.maximum(n @ -x, 0.0)[..., None]
            else:
                to = x - p
                d2 = np.maximum(np.sum(to * to, axis=-1), 1e-12)
                cos = np.maximum(np.sum(n * to, axis=-1) / np.sqrt(d2), 0.0)
                total += rgb * (cos / d2)[..., None]
        return albedo * total


def grid(w, h):
    """Texel centres' uv of a w x h bake, rows v ascending."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    return np.meshgrid(u, v)


def check_uv_map(shape, to_world, uv_to_local, name):
    """Mitsuba's own parameterisation agrees with the formula the bake uses."""
    for uv in [(0.13, 0.27), (0.81, 0.64), (0.5, 0.9)]:
        si = shape.eval_parameterization(mi.Point2f(*uv))
        p = np.array(si.p)
        local = uv_to_local(np.array([uv[0]]), np.array([uv[1]]))[0]
        want = (to_world @ np.append(local, 1.0))[:3]
        if not np.allclose(p, want, atol=1e-4):
            raise SystemExit("%s: Mitsuba's uv map differs from the bake's at %s: %s against %s" % (name, uv, p, want))


def bake_bitmap(radiance):
    """An RGB float texture whose lookup at uv returns radiance[v row, u column]."""
    return {
        "type": "bitmap",
        "data": mi.TensorXf(np.ascontiguousarray(radiance, dtype=np.float32)),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": "clamp",
    }


def bitmap_row_order():
    """Whether Mitsuba's bitmap lookup at v reads row v * h from the top
    (False) or from the bottom (True): measured, not assumed."""
    data = np.zeros((2, 1, 3), dtype=np.float32)
    data[0, 0] = 1.0
    tex = mi.load_dict({"type": "bitmap", "data": mi.TensorXf(data), "raw": True, "filter_type": "nearest"})
    si = mi.SurfaceInteraction3f()
    si.uv = mi.Point2f(0.5, 0.25)
    return float(tex.eval(si)[0]) < 0.5


def rough_variant(path, scene, folder, roughness, out):
    """The scene with every mirror at `roughness`, written into `out` (its
    assets named by absolute path) for cubeflect to render: each mirror's
    inline `material = { kind = "mirror", ... }` gains the key."""
    if not 0.0 <= roughness <= 1.0:
        fail(path, "--roughness must be 0 to 1, got %s" % roughness)
    mirrors = [o for o in scene.get("object", []) if o.get("material", {}).get("kind") == "mirror"]
    if any("roughness" in o["material"] for o in mirrors):
        fail(path, "--roughness: a mirror already has a roughness")
    text = open(path).read()
    marker = 'kind = "mirror"'
    if text.count(marker) != len(mirrors):
        fail(path, "--roughness needs each mirror's material written inline as %s" % marker)
    text = text.replace(marker, '%s, roughness = %r' % (marker, roughness))
    text = text.replace('"assets/', '"%s/' % os.path.join(folder, "assets"))
    os.makedirs(out, exist_ok=True)
    variant = os.path.join(out, "scene.toml")
    with open(variant, "w") as f:
        f.write(text)
    with open(variant, "rb") as f:
        return variant, tomllib.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--bounces", type=int)
    ap.add_argument("--cubeflect", help="the cubeflect binary to score against Mitsuba")
    ap.add_argument("--lookups", default="infinite,box,distance,hybrid,trace")
    ap.add_argument("--ssaa", type=int, default=4)
    ap.add_argument("--cube-size", default="128", help="the probes' cube size (default 128, the bench's)")
    ap.add_argument("--ref-spp", type=int, default=256)
    ap.add_argument("--also-no-self", action="store_true", help="also score each probe lookup with --no-self")
    ap.add_argument(
        "--roughness",
        type=float,
        help="give every mirror this roughness (the scene is written to OUT with it, for cubeflect too)",
    )
    ap.add_argument(
        "--expect-reference-db",
        type=float,
        help="fail unless cubeflect's reference is at least this close to Mitsuba's picture inside the mirrors",
    )
    ap.add_argument(
        "--expect-trace-db",
        type=float,
        help="fail unless trace is at least this close to Mitsuba's picture inside the mirrors",
    )
    ap.add_argument(
        "--expect-hybrid-within",
        type=float,
        help="fail unless hybrid's in-mirror PSNR against Mitsuba is at most this far under trace's",
    )
    args = ap.parse_args()
    expects = (args.expect_reference_db, args.expect_trace_db, args.expect_hybrid_within)
    if any(e is not None for e in expects) and not args.cubeflect:
        ap.error("--expect-* need --cubeflect")
    if args.expect_trace_db is not None and "trace" not in args.lookups.split(","):
        ap.error("--expect-trace-db needs trace in --lookups")
    if args.expect_hybrid_within is not None and not {"hybrid", "trace"} <= set(args.lookups.split(",")):
        ap.error("--expect-hybrid-within needs hybrid and trace in --lookups")
    path = args.scene
    with open(path, "rb") as f:
        scene = tomllib.load(f)
    folder = os.path.dirname(os.path.abspath(path))
    if args.roughness is not None:
        path, scene = rough_variant(path, scene, folder, args.roughness, args.out)
    render = scene.get("render", {})
    width = args.width or render.get("width", 640)
    height = args.height or render.get("height", 480)
    bounces = args.bounces if args.bounces is not None else render.get("bounces", 1)
    cam = scene["camera"]
    if "scene" in scene:
        fail(path, "[scene] (a glTF file) is not supported")
    if "animate" in cam or any("animate" in o for o in scene.get("object", [])):
        fail(path, "motion (a camera orbit, an object's animate) is not supported: the picture is of time 0")
    if render.get("tonemap", "clamp") != "clamp" or render.get("exposure", 0.0) != 0.0:
        fail(path, "only the default display (tonemap clamp, exposure 0) is supported: mitsuba.png is clamped sRGB")
    shading = Shading(scene, path)
    flip_v = bitmap_row_order()
    textures = {}
    shapes = {}
    mask_shapes = {}

    def add(shape, emitter, mirror=None):
        key = "s%03d" % len(shapes)
        black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
        s = dict(shape)
        if mirror is not None:
            tint, roughness = mirror
            s["bsdf"] = {
                "type": "conductor",
                "material": "none",
                "specular_reflectance": {"type": "rgb", "value": list(tint)},
            }
            if roughness > 0.0:
                # cubeflect's rough mirror: GGX, alpha the roughness squared.
                s["bsdf"].update({"type": "roughconductor", "distribution": "ggx", "alpha": roughness * roughness})
        else:
            s["bsdf"] = black
            s["emitter"] = emitter
        shapes[key] = s
        m = dict(shape)
        m["bsdf"] = black
        if mirror is not None:
            m["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}
        mask_shapes[key] = m

    def emitter_for(material, sample_points):
        """The area emitter of a lambert or unlit surface: its radiance
        baked at the texel centres `sample_points` gives (p, n, our uv)."""
        kind = material.get("kind")
        color = np.array(material.get("color", [1.0, 1.0, 1.0]))
        if kind == "unlit" and "texture" not in material:
            return {"type": "area", "radiance": {"type": "rgb", "value": list(color)}}
        p, n, ours = sample_points
        albedo = np.broadcast_to(color, p.shape).copy()
        if "texture" in material:
            tex_path = os.path.join(folder, material["texture"])
            if tex_path not in textures:
                textures[tex_path] = Texture(tex_path)
            albedo = albedo * textures[tex_path].sample(ours[..., 0], ours[..., 1])
        radiance = albedo if kind == "unlit" else shading.lambert(albedo, p, n)
        if flip_v:
            radiance = radiance[::-1]
        return {"type": "area", "radiance": bake_bitmap(radiance)}

    def rectangle(name, to_world, material, ours_of_local, extent):
        """A Mitsuba rectangle ([-1, 1]^2 at z = 0, facing +z, uv = (x + 1) / 2,
        (y + 1) / 2) placed by to_world; `ours_of_local` gives cubeflect's uv
        at its local points."""
        mat = mi.ScalarTransform4f(to_world.tolist())
        shape = {"type": "rectangle", "to_world": mat}
        if material.get("kind") == "mirror":
            add(shape, None, mirror_tint(material))
            return
        probe = mi.load_dict(shape)
        uv_to_local = lambda u, v: np.stack([2 * u - 1, 2 * v - 1, np.zeros_like(u)], axis=-1)
        check_uv_map(probe, to_world, uv_to_local, name)
        w = int(min(MAX_SIDE, max(8, extent[0] * TEXELS_PER_UNIT)))
        h = int(min(MAX_SIDE, max(8, extent[1] * TEXELS_PER_UNIT)))
        u, v = grid(w, h)
        local = uv_to_local(u, v)
        p = local @ to_world[:3, :3].T + to_world[:3, 3]
        normal = np.linalg.inv(to_world[:3, :3]).T @ np.array([0.0, 0.0, 1.0])
        n = np.broadcast_to(normal / np.linalg.norm(normal), p.shape)
        add(shape, emitter_for(material, (p, n, ours_of_local(local))))

    def mirror_tint(material):
        if material.get("fresnel", False):
            fail(path, "only mirrors without Fresnel are supported")
        return material.get("tint", [1.0, 1.0, 1.0]), material.get("roughness", 0.0)

    for o in scene.get("object", []):
        name = o.get("name", o["mesh"])
        material = o.get("material")
        if material is None or material.get("kind") not in ("lambert", "unlit", "mirror"):
            fail(path, "object %r: material %r is not supported" % (name, material))
        m = object_matrix(o)
        mesh = o["mesh"]
        if mesh == "plane":
            # cubeflect's plane: 2x2 in XZ facing +Y, uv ((x + 1) / 2, (z + 1) / 2).
            # The rectangle's (x, y, 0) is the plane's (x, 0, -y).
            adapter = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
            to_world = m @ adapter
            ours = lambda l: np.stack([(l[..., 0] + 1) / 2, (-l[..., 1] + 1) / 2], axis=-1)
            extent = (2 * np.linalg.norm(to_world[:3, 0]), 2 * np.linalg.norm(to_world[:3, 1]))
            rectangle(name, to_world, material, ours, extent)
        elif mesh == "cube":
            if "texture" in material:
                fail(path, "object %r: a textured cube is not supported" % name)
            # Six rectangles, each facing out of the [-1, 1]^3 cube.
            for axis in range(3):
                for sign in (1.0, -1.0):
                    z = np.zeros(3)
                    z[axis] = sign
                    helper = np.array([0.0, 1.0, 0.0]) if axis != 1 else np.array([0.0, 0.0, 1.0])
                    x = np.cross(helper, z)
                    y = np.cross(z, x)
                    face = np.eye(4)
                    face[:3, 0], face[:3, 1], face[:3, 2], face[:3, 3] = x, y, z, z
                    to_world = m @ face
                    extent = (2 * np.linalg.norm(to_world[:3, 0]), 2 * np.linalg.norm(to_world[:3, 1]))
                    ours = lambda l: np.zeros(l.shape[:-1] + (2,))
                    rectangle("%s face %d%+d" % (name, axis, sign), to_world, material, ours, extent)
        elif mesh == "sphere":
            if "texture" in material:
                fail(path, "object %r: a textured sphere is not supported" % name)
            if isinstance(o.get("scale"), list) and len(set(o["scale"])) != 1:
                fail(path, "object %r: a sphere scaled unevenly (an ellipsoid) is not supported" % name)
            mat = mi.ScalarTransform4f(m.tolist())
            shape = {"type": "sphere", "to_world": mat}
            if material["kind"] == "mirror":
                add(shape, None, mirror_tint(material))
                continue
            # Mitsuba's sphere: positions from its own parameterisation,
            # evaluated texel by texel (no formula assumed).
            probe = mi.load_dict(shape)
            radius = np.linalg.norm(m[:3, 0])
            w = int(min(MAX_SIDE, max(16, 2 * math.pi * radius * TEXELS_PER_UNIT)))
            h = max(8, w // 2)
            u, v = grid(w, h)
            p = np.zeros((h, w, 3))
            n = np.zeros((h, w, 3))
            for j in range(h):
                for i in range(w):
                    si = probe.eval_parameterization(mi.Point2f(u[j, i], v[j, i]))
                    p[j, i] = np.array(si.p)
                    n[j, i] = np.array(si.n)
            add(shape, emitter_for(material, (p, n, np.zeros((h, w, 2)))))
        elif mesh.lower().endswith(".obj") and material["kind"] == "mirror":
            with open(os.path.join(folder, mesh)) as f:
                if not any(line.startswith("vn ") for line in f):
                    # cubeflect weighs a vertex's faces by area, Mitsuba by angle.
                    fail(path, "object %r: an OBJ without normals is not supported" % name)
            # Mitsuba's own OBJ loader (the file's normals), placed as cubeflect places it.
            shape = {
                "type": "obj",
                "filename": os.path.join(folder, mesh),
                "to_world": mi.ScalarTransform4f(m.tolist()),
            }
            add(shape, None, mirror_tint(material))
        else:
            fail(path, "object %r: mesh %r is not supported (plane, cube, sphere; an OBJ mirror)" % (name, mesh))

    up = cam.get("up", [0.0, 1.0, 0.0])
    sensor = {
        "type": "perspective",
        "fov": cam.get("fov_y", 45.0),  # cubeflect's default
        "fov_axis": "y",
        "to_world": mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"], up=up),
        "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"}},
        "sampler": {"type": "stratified", "sample_count": args.spp},
    }
    env = {"type": "constant", "radiance": {"type": "rgb", "value": list(shading.ambient)}}
    base = {
        "type": "scene",
        # `bounces` reflections, then the surface met: Mitsuba's depth counts
        # the path's vertices. A mirror met with none left is black here,
        # where cubeflect shows the environment: compare at enough bounces.
        "integrator": {"type": "path", "max_depth": bounces + 1, "rr_depth": 1000, "hide_emitters": False},
        "sensor": sensor,
        "env": env,
    }
    os.makedirs(args.out, exist_ok=True)
    image = mi.render(mi.load_dict({**base, **shapes}))
    mi.Bitmap(image).write(os.path.join(args.out, "mitsuba.exr"))
    # The mirrors alone, white, everything else black: a pixel whose every
    # sample met a mirror first is inside it.
    mask_scene = {**base, **mask_shapes}
    mask_scene["integrator"] = {"type": "path", "max_depth": 1}
    mask_scene["env"] = {"type": "constant", "radiance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
    coverage = np.array(mi.render(mi.load_dict(mask_scene)))
    inside = (coverage[..., 0] > 0.999).astype(np.uint8) * 255
    mi.Bitmap(np.repeat(inside[..., None], 3, axis=2)).write(os.path.join(args.out, "mirror_mask.png"))
    display = mi.Bitmap(image).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True)
    display.write(os.path.join(args.out, "mitsuba.png"))
    print("wrote %s/mitsuba.exr, mitsuba.png and mirror_mask.png (%d mirror pixels)" % (args.out, int((inside > 0).sum())))
    if args.cubeflect:
        scores = score(args, path, (width, height, bounces))
        failed = []
        reference = scores["reference"]
        if args.expect_reference_db is not None and reference < args.expect_reference_db:
            failed.append("the reference is %.2f dB from Mitsuba inside the mirrors, under %.2f" % (reference, args.expect_reference_db))
        # hybrid against trace is relative: trace's own floor keeps a fault
        # both share (the trace pass's shading) from passing.
        if args.expect_trace_db is not None and scores["trace"] < args.expect_trace_db:
            failed.append("trace is %.2f dB from Mitsuba inside the mirrors, under %.2f" % (scores["trace"], args.expect_trace_db))
        if args.expect_hybrid_within is not None:
            gap = scores["trace"] - scores["hybrid"]
            if gap > args.expect_hybrid_within:
                failed.append("hybrid is %.2f dB under trace inside the mirrors, more than %.2f" % (gap, args.expect_hybrid_within))
        if failed:
            sys.exit("%s: %s" % (path, "; ".join(failed)))


def score(args, path, size):
    """cubeflect's pictures of the scene against Mitsuba's."""
    width, height, bounces = size
    common = ["--width", str(width), "--height", str(height), "--bounces", str(bounces)]
    runs = [("reference %d spp" % args.ref_spp, ["reference", path, "--spp", str(args.ref_spp)] + common)]
    for lookup in args.lookups.split(","):
        flags = ["--lookup", lookup, "--ssaa", str(args.ssaa)]
        if lookup != "trace":
            flags += ["--cube-size", args.cube_size]
        runs.append(("%s, ssaa %d" % (lookup, args.ssaa), ["render", path] + flags + common))
        if args.also_no_self and lookup != "trace":
            runs.append(("%s_no_self, ssaa %d" % (lookup, args.ssaa), ["render", path, "--no-self"] + flags + common))
    mitsuba = os.path.join(args.out, "mitsuba.png")
    mask = os.path.join(args.out, "mirror_mask.png")
    print("%-24s %10s %14s" % ("cubeflect", "psnr", "psnr, mirrors"))
    in_mirrors = {}
    for label, cmd in runs:
        out = os.path.join(args.out, label.split(",")[0].split(" ")[0] + ".png")
        subprocess.run([args.cubeflect] + cmd + ["--out", out], check=True, capture_output=True)
        scores = []
        for extra in ([], ["--mask", mask]):
            r = subprocess.run(
                [args.cubeflect, "compare", out, mitsuba, "--json"] + extra, check=True, capture_output=True, text=True
            )
            scores.append(json.loads(r.stdout)["psnr"])
        print("%-24s %7.2f dB %11.2f dB" % (label, scores[0], scores[1]))
        in_mirrors[label.split(",")[0].split(" ")[0]] = scores[1]
    return in_mirrors


if __name__ == "__main__":
    main()
