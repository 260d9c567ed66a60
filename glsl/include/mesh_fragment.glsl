// Materials: unlit, lambert, and mirror (tint x what the reflected ray sees, no
// Fresnel). A mirror looks its probe up by `lookup` (a planar probe its own
// way, planar_reflection); with TRACE defined (the
// main pass of lookups "trace" and "hybrid") it can trace the ray instead. In
// probe faces alpha holds the distance from the view origin (in scene
// diagonals), which the
// distance lookup searches (negated on mirrors with "hybrid"); in the main
// view it says how a mirror pixel was shaded (LOOKED_UP, TRACED).
#include "raster.glsl"
#if defined(TRACE)
#include "trace.glsl"
#else
#include "shading.glsl"
#if defined(STATIC_INDEXING)
#include "static_index.glsl"
#endif
#endif

#if !defined(STATIC_INDEXING)
vec3 sample_texture(int i, vec2 uv) {
    return texture(textures[i], uv).rgb;
}
#endif

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec2 v_uv;
layout(location = 3) flat in uint v_view;

layout(location = 0) out vec4 out_color;

// Parallax correction: where the reflected ray from p leaves the proxy box,
// seen from the probe centre. Outside the box (or on no exit) the direction alone.
vec3 box_direction(Draw d, vec3 p, vec3 r) {
    vec3 safe = mix(vec3(1e-30), r, greaterThan(abs(r), vec3(1e-30)));
    vec3 t1 = (d.box_min.xyz - p) / safe;
    vec3 t2 = (d.box_max.xyz - p) / safe;
    vec3 far_t = max(t1, t2);
    float t = min(min(far_t.x, far_t.y), far_t.z);
    return t > 0.0 ? p + r * t - d.probe.xyz : r;
}

// Distance impostor search: the point on p + t r where the ray meets the
// surface the probe stored (distance from its centre in alpha): linear steps,
// denser near the mirror, then regula falsi on the bracketing step.
vec3 distance_direction(int slot, Draw d, vec3 p, vec3 r) {
    // A degenerate direction (a zero normal's reflection) searches nothing.
    if (!(dot(r, r) > 1e-24)) {
        return r;
    }
    const int STEPS = 24;
    const int REFINE = 5;
    vec3 x = p - d.probe.xyz;
    float t_max = frame.scene.y * 2.0;
    float t0 = 0.0;
    float f0 = sample_probe4(slot, d.params.w, x).a * frame.scene.y - length(x);
    for (int k = 1; k <= STEPS; ++k) {
        float s = float(k) / float(STEPS);
        float t1 = t_max * s * s;
        vec3 q = x + r * t1;
        float f1 = sample_probe4(slot, d.params.w, q).a * frame.scene.y - length(q);
        if (f1 <= 0.0 && f0 > 0.0) {
            for (int i = 0; i < REFINE; ++i) {
                float tm = t0 + (t1 - t0) * f0 / (f0 - f1);
                vec3 qm = x + r * tm;
                float fm = sample_probe4(slot, d.params.w, qm).a * frame.scene.y - length(qm);
                if (fm > 0.0) {
                    t0 = tm;
                    f0 = fm;
                } else {
                    t1 = tm;
                    f1 = fm;
                }
            }
            return x + r * (t0 + (t1 - t0) * f0 / (f0 - f1));
        }
        t0 = t1;
        f0 = f1;
    }
    return r;
}

// Lookup "hybrid". Vulkan's cube face selection: face f's coordinates are
// (dot(A, d), dot(B, d)) / dot(M, d), each in [-1, 1].
const vec3 FACE_A[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0), vec3(-1, 0, 0));
const vec3 FACE_B[6] = vec3[6](vec3(0, -1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, -1, 0), vec3(0, -1, 0));
const vec3 FACE_M[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, -1, 0), vec3(0, 0, 1), vec3(0, 0, -1));

int cube_face(vec3 d) {
    vec3 a = abs(d);
    if (a.x >= a.y && a.x >= a.z) {
        return d.x >= 0.0 ? 0 : 1;
    }
    if (a.y >= a.z) {
        return d.y >= 0.0 ? 2 : 3;
    }
    return d.z >= 0.0 ? 4 : 5;
}

const int MARCH_HIT = 0;     // dir: where the ray meets a stored surface
const int MARCH_SKY = 1;     // the ray leaves every stored surface behind: dir = r
const int MARCH_UNKNOWN = 2; // the ray passes behind a stored surface, or ran out of steps

// How far apart (in texel angles times the distance) the four texels of a
// bilinear lookup may lie and still be one surface (a surface tilted up to
// about 56 degrees from facing the probe); farther apart they straddle a
// silhouette, where interpolation spans the gap between near and far, or a
// surface too slanted to trust. Measured on scenes/room.toml at 160x120,
// ssaa 4, cube 256 (in-mirror PSNR against the 64 spp reference / share of
// mirror pixels traced): 8 gave 35.9 dB / 31%, 4 gave 36.1 / 33%, 2 gave
// 37.0 / 37%, 1.5 (the choice) 37.2 / 42%, 1 gave 37.6 / 51%; trace 38.0 dB.
const float SLANT_TEXELS = 1.5;

struct March {
    int status;
    vec3 dir;
};

// The stored distance in direction q at `level`, bilinear over the face's
// texel centres, and how far apart its four texels are (huge where the sky
// meets a surface: no interpolation there, the nearest texel's value).
float stored_distance(int first_layer, vec3 q, int level, out float spread) {
    int f = cube_face(q);
    vec2 st = vec2(dot(FACE_A[f], q), dot(FACE_B[f], q)) / dot(FACE_M[f], q) * 0.5 + 0.5;
    int side = textureSize(distances, level).x;
    vec2 c = st * float(side) - 0.5;
    vec2 fl = floor(c);
    vec2 w = c - fl;
    ivec2 i0 = clamp(ivec2(fl), ivec2(0), ivec2(side - 1));
    ivec2 i1 = clamp(ivec2(fl) + 1, ivec2(0), ivec2(side - 1));
    int layer = first_layer + f;
    float d00 = texelFetch(distances, ivec3(i0.x, i0.y, layer), level).r;
    float d10 = texelFetch(distances, ivec3(i1.x, i0.y, layer), level).r;
    float d01 = texelFetch(distances, ivec3(i0.x, i1.y, layer), level).r;
    float d11 = texelFetch(distances, ivec3(i1.x, i1.y, layer), level).r;
    float lo = min(min(d00, d10), min(d01, d11));
    float hi = max(max(d00, d10), max(d01, d11));
    if (isinf(hi)) {
        spread = isinf(lo) ? 0.0 : 3.0e38;
        ivec2 n = clamp(ivec2(floor(st * float(side))), ivec2(0), ivec2(side - 1));
        return texelFetch(distances, ivec3(n, layer), level).r;
    }
    spread = hi - lo;
    return mix(mix(d00, d10, w.x), mix(d01, d11, w.x), w.y);
}

// The first crossing of the ray p + t r (view-relative) with the surface the
// probe stored: the points whose distance from the centre equals the stored
// distance in their direction, interpolated bilinearly between texel centres.
// Coarse levels bound that surface from below (the min of each texel's
// neighbourhood): where the ray stays nearer than the bound over a texel's
// whole cone it skips the cone, else it refines. At the finest level it
// compares ray and surface where it enters and leaves each texel's cone and
// finds a crossing between by regula falsi, exact to float precision within
// the interpolated surface. A crossing where the four texels straddle a
// silhouette is on no real surface: what the ray meets there was hidden from
// the probe centre, and the march cannot answer.
March hybrid_march(Draw d, vec3 p, vec3 r) {
    vec3 x = p - d.probe.xyz;
    if (!(dot(r, r) > 1e-24)) {
        return March(MARCH_UNKNOWN, r);
    }
    int first_layer = int(d.box_min.w) * 6;
    int max_layers = textureSize(distances, 0).z / 2;
    int base = d.params.w;
    int top = textureQueryLevels(distances) - 1;
    // Cones at most two levels above the base (4x4 texels): with wider ones
    // the march let rays that meet the reflected floor near the horizon pass
    // as sky (scenes/two_mirrors.toml, 640x480, cube 128: 1244 such pixels
    // against 33 at two levels and 2 with none; in-mirror PSNR 29.3 dB
    // against trace's 37.8, and 37.7 dB capped). The cause is not found;
    // the bound each level keeps checks out against the level below.
    top = min(top, base + 2);
    int level = top;
    float beyond = frame.scene.y * 1.01; // nothing is stored farther from the centre
    float texel_angle = 2.0 / float(textureSize(distances, base).x);
    float t = 0.0;
    float spread;
    for (int i = 0; i < 384; ++i) {
        vec3 q = x + r * t;
        float here = length(q);
        if (here > beyond) {
            return March(MARCH_SKY, r);
        }
        int f = cube_face(q);
        vec2 st = vec2(dot(FACE_A[f], q), dot(FACE_B[f], q)) / dot(FACE_M[f], q) * 0.5 + 0.5;
        int side = textureSize(distances, level).x;
        ivec2 texel = clamp(ivec2(floor(st * float(side))), ivec2(0), ivec2(side - 1));
        // Where the ray leaves the texel's cone: its four side planes pass
        // through the centre.
        vec2 lo = vec2(texel) / float(side) * 2.0 - 1.0;
        vec2 hi = vec2(texel + 1) / float(side) * 2.0 - 1.0;
        vec3 planes[4] = vec3[4](FACE_A[f] - lo.x * FACE_M[f], FACE_A[f] - hi.x * FACE_M[f],
                                 FACE_B[f] - lo.y * FACE_M[f], FACE_B[f] - hi.y * FACE_M[f]);
        float t_exit = 3.0e38;
        for (int k = 0; k < 4; ++k) {
            float den = dot(planes[k], r);
            if (abs(den) > 1e-30) {
                float th = -dot(planes[k], x) / den;
                if (th > t) {
                    t_exit = min(t_exit, th);
                }
            }
        }
        // Out of the cone forever: far enough that any stored surface is passed.
        float t_out = min(t_exit, t + 2.0 * beyond);
        float next = t_out * (1.0 + 1e-6) + 1e-6 * max(here, 1e-6);
        if (level > base) {
            int layer = first_layer + f;
            float dmin = texelFetch(distances, ivec3(texel, layer), level).r;
            float dmax = texelFetch(distances, ivec3(texel, layer + max_layers), level).r;
            // |x + r t| is convex in t: its largest value on the segment is at an end.
            float there = length(x + r * t_out);
            if (max(here, there) < dmin) {
                t = next;
                level = min(level + 1, top);
            } else {
                // The ray may meet (or, past dmax, has passed) a surface here.
                level = here > dmax ? base : level - 1;
            }
            continue;
        }
        float f_in = stored_distance(first_layer, q, base, spread) - here;
        if (f_in <= 0.0) {
            // Behind the surface where the cone begins: the ray started
            // behind it, or crossed a face edge where the faces disagree.
            return March(MARCH_UNKNOWN, q);
        }
        vec3 q_out = x + r * t_out;
        float f_out = stored_distance(first_layer, q_out, base, spread) - length(q_out);
        if (f_out <= 0.0) {
            float a = t, fa = f_in, b = t_out, fb = f_out;
            for (int k = 0; k < 10; ++k) {
                // Bisection where an end is the sky (+inf): no secant there.
                float m = isinf(fa) || isinf(fb) || fa - fb <= 0.0 ? 0.5 * (a + b) : a + (b - a) * fa / (fa - fb);
                vec3 qm = x + r * m;
                float fm = stored_distance(first_layer, qm, base, spread) - length(qm);
                if (fm > 0.0) {
                    a = m;
                    fa = fm;
                } else {
                    b = m;
                    fb = fm;
                }
            }
            float w = isinf(fa) ? 1.0 : fa / max(fa - fb, 1e-30);
            vec3 h = x + r * (a + (b - a) * w);
            float dh = stored_distance(first_layer, h, base, spread);
            if (isinf(dh) || spread > dh * texel_angle * SLANT_TEXELS) {
                return March(MARCH_UNKNOWN, h);
            }
            return March(MARCH_HIT, h);
        }
        t = next;
        level = min(level + 1, top);
    }
    return March(MARCH_UNKNOWN, x + r * t);
}

// Planar probe `layer` whose camera is views[view], at q (relative to that
// camera's eye): where q projects in its image (rows top to bottom), and
// whether it lies inside the image in front of the camera.
vec2 planar_uv(uint view, vec3 q, out bool inside) {
    vec4 c = views[view].world_to_clip * vec4(q, 1.0);
    vec2 ndc = c.xy / c.w;
    inside = c.w > 0.0 && all(lessThanEqual(abs(ndc), vec2(1.0)));
    return vec2(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
}

// A planar probe's reflection. In the view its camera was mirrored from (the
// main view, or the planar probe whose image shows this mirror: box_max.w)
// the mirrored camera sees through each mirror pixel exactly what its
// reflected ray meets: the pixel's own position in the image. Any other
// view's reflected ray does not
// pass through that camera's eye: it is searched in the image against the
// stored distances (linear steps denser near the mirror, then regula falsi,
// as the distance lookup searches a cube); a ray leaving the image, or
// meeting nothing stored, shows the environment.
const float PLANAR_SILHOUETTE = 0.05;

vec3 planar_reflection(Draw d, vec3 p, vec3 r) {
    if (!(dot(r, r) > 1e-24) && v_view != uint(d.box_max.w)) {
        return env_radiance(r);
    }
    uint view = uint(d.params.w);
    float layer = float(d.params.y);
    vec3 x = p - d.probe.xyz;
    bool inside;
    if (v_view == uint(d.box_max.w)) {
        vec2 uv = planar_uv(view, x, inside);
        return textureLod(planar_probes, vec3(uv, layer), 0.0).rgb;
    }
    const int STEPS = 32;
    const int REFINE = 6;
    float t_max = frame.scene.y * 2.0;
    float t0 = 0.0;
    float f0 = 3.0e38;
    // The stored distance is |alpha|: with lookup "hybrid" mirrors store it negated.
    for (int k = 1; k <= STEPS; ++k) {
        float s = float(k) / float(STEPS);
        float t1 = t_max * s * s;
        vec3 q = x + r * t1;
        vec2 uv = planar_uv(view, q, inside);
        if (!inside) {
            break;
        }
        float f1 = abs(textureLod(planar_probes, vec3(uv, layer), 0.0).a) * frame.scene.y - length(q);
        if (f1 <= 0.0 && f0 > 0.0) {
            for (int i = 0; i < REFINE; ++i) {
                float tm = f0 > 1.0e38 ? 0.5 * (t0 + t1) : t0 + (t1 - t0) * f0 / (f0 - f1);
                vec3 qm = x + r * tm;
                vec2 um = planar_uv(view, qm, inside);
                float fm = abs(textureLod(planar_probes, vec3(um, layer), 0.0).a) * frame.scene.y - length(qm);
                if (fm > 0.0) {
                    t0 = tm;
                    f0 = fm;
                } else {
                    t1 = tm;
                    f1 = fm;
                }
            }
            // A crossing of one surface closes the bracket; where the stored
            // distance still jumps across it, the ray passed behind a
            // silhouette (what it meets there was hidden from the mirrored
            // eye): no answer here, search on.
            if (f0 - f1 <= PLANAR_SILHOUETTE * length(x + r * t1)) {
                vec2 uv_hit = planar_uv(view, x + r * t1, inside);
                return textureLod(planar_probes, vec3(uv_hit, layer), 0.0).rgb;
            }
            f1 = -1.0;
        }
        t0 = t1;
        f0 = f1;
    }
    return env_radiance(r);
}

// What the main pass writes in alpha for a mirror: the probe answered, or the
// ray was traced (lookup "hybrid" counts these); 0 for every other surface.
const float LOOKED_UP = 1.0;
const float TRACED = 2.0;
float g_lookup = 0.0;

// The roughness of the mirror being shaded: the probe is read through its
// prefiltered levels at the lobe's centre direction (what each lookup's
// parallax correction finds for the mirror direction), and a rough mirror
// is never traced.
float g_roughness = 0.0;

vec3 reflection(Draw d, vec3 p, vec3 n, vec3 r) {
    int slot = d.params.y;
    if (slot >= 0 && d.params.z == LOOKUP_PLANAR) {
        g_lookup = LOOKED_UP;
        return planar_reflection(d, p, r);
    }
    if (slot >= 0) {
        vec3 dir = r;
        g_lookup = LOOKED_UP;
        if (d.params.z == LOOKUP_BOX) {
            dir = box_direction(d, p, r);
        } else if (d.params.z == LOOKUP_DISTANCE) {
            dir = distance_direction(slot, d, p, r);
        } else if (d.params.z == LOOKUP_HYBRID) {
            March m = hybrid_march(d, p, r);
            if (m.status == MARCH_SKY) {
                // Nothing stored is met: the environment itself, at its own
                // resolution rather than the probe's (rough: the probe's blur).
                return g_roughness > 0.0 ? sample_rough(slot, d.params.w, r, g_roughness) : env_radiance(r);
            }
            vec4 seen = sample_probe4(slot, d.params.w, m.dir);
            if (g_roughness > 0.0) {
                return sample_rough(slot, d.params.w, m.dir, g_roughness);
            }
#if defined(TRACE)
            // Only where the probe cannot answer (main pass; probe passes keep
            // the march's guess, see README): the ray passes behind what the
            // probe saw, or meets a mirror, whose look the probe stored for
            // rays through its centre only (its faces mark mirrors with a
            // negative alpha).
            if (m.status == MARCH_UNKNOWN || seen.a < 0.0) {
                g_lookup = TRACED;
                return trace_radiance(p + n * ray_offset(p), r, int(d.probe.w));
            }
#endif
            return seen.rgb;
        }
        return sample_rough(slot, d.params.w, dir, g_roughness);
    }
#if defined(TRACE)
    if (slot == REFLECT_TRACE) {
        g_lookup = TRACED;
        return trace_radiance(p + n * ray_offset(p), r, int(d.probe.w));
    }
#endif
    return env_radiance(r);
}

void main() {
    Draw d = draws[pc.draw_index];
    Material m = materials[d.params.x];
    vec3 n = normalize(v_normal);
    vec3 c;
    if (m.params.x == MATERIAL_MIRROR) {
        // The view origin is the eye, so the view vector is the position itself.
        vec3 r = reflect(normalize(v_position), n);
        float cos_v = dot(-normalize(v_position), n);
        g_roughness = intBitsToFloat(m.params.w);
        if (g_roughness > 0.0) {
            // Split sum: the prefiltered radiance times the directional
            // albedo, F0 A + B with Fresnel, tint (A + B) without.
            vec2 ab = dfg_lookup(cos_v, g_roughness);
            vec3 albedo = m.params.z != 0 ? m.color.rgb * ab.x + vec3(ab.y) : m.color.rgb * (ab.x + ab.y);
            c = albedo * reflection(d, v_position, n, r);
        } else {
            c = mirror_reflectance(m, cos_v) * reflection(d, v_position, n, r);
        }
    } else {
        vec3 base = m.color.rgb;
        if (m.params.y >= 0) {
            base *= sample_texture(m.params.y, v_uv);
        }
        c = m.params.x == MATERIAL_LAMBERT ? lambert(base, n, v_position, views[v_view]) : base;
    }
    // Probe faces keep the distance from their centre in alpha (lookup
    // "distance"; "hybrid" negates it on mirrors); the main view says how
    // each mirror pixel was shaded.
    // In units of the scene's diagonal: half floats keep their relative
    // precision at any scene scale (and do not overflow past 65504 units).
    float away = length(v_position) / frame.scene.y;
    bool marked = m.params.x == MATERIAL_MIRROR && frame.scene.z > 0.5;
    out_color = vec4(c, v_view == 0u ? g_lookup : (marked ? -away : away));
}
