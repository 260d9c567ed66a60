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
#if defined(DEFER_TRACE)
#include "rays.glsl"
// Fragments run before the depth test would have culled them, so that a
// fragment that appends a ray is one the depth test kept (a nearer one may
// still cover it later: the trace pass checks the pixel still holds it).
layout(early_fragment_tests) in;
#endif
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
// Why a march could not answer (March.why; the main pass's alpha says it).
const int WHY_BEHIND = 0;     // the ray starts behind the stored surface
const int WHY_SILHOUETTE = 1; // it crosses the stored surface in a cell that is not smooth
const int WHY_STEPS = 2;      // out of steps
const int WHY_MIRROR = 3;     // it met a mirror

struct March {
    int status;
    vec3 dir;
    int why;
};

// The side of the distance pyramid's level `level`. Not textureSize with a
// varying level: on lavapipe (Mesa 25.0.7) that query inside the march's
// loop returned the next level's size at level 0 (64 for a 128 image) while
// the same query outside the loop gave 128; level 0's size shifted is exact
// (every level halves: cube sizes are powers of two).
int level_side(int level) {
    return max(textureSize(distances, 0).x >> level, 1);
}

// The inverse depth (0: the sky) at texel i of `layer`: |(a, b, 1)| at its
// centre over the distance stored there.
float inverse_depth(ivec2 i, int layer, int level) {
    float side = float(level_side(level));
    vec2 ab = (vec2(i) + 0.5) / side * 2.0 - 1.0;
    return sqrt(1.0 + dot(ab, ab)) / texelFetch(distances, ivec3(i, layer), level).r;
}

// The inverse depths of the cell whose first texel is i: (i), (i + x),
// (i + y), (i + x + y).
vec4 cell_inverse_depths(ivec2 i, int layer, int level) {
    return vec4(inverse_depth(i, layer, level), inverse_depth(i + ivec2(1, 0), layer, level),
                inverse_depth(i + ivec2(0, 1), layer, level), inverse_depth(i + ivec2(1, 1), layer, level));
}

// Where in (0, s_max] the quadratic g0 + g1 s + g2 s^2 (g0 > 0) first
// reaches zero; -1 where it stays positive.
float first_root(float g0, float g1, float g2, float s_max) {
    float s = -1.0;
    if (abs(g2) <= 1e-12 * (abs(g1) + abs(g0) / max(s_max, 1e-30))) {
        s = g1 < 0.0 ? -g0 / g1 : -1.0;
    } else {
        float disc = g1 * g1 - 4.0 * g2 * g0;
        if (disc < 0.0) {
            return -1.0;
        }
        // The two roots without cancellation; g0 > 0 keeps both non-zero.
        float h = -0.5 * (g1 + (g1 >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
        float r1 = h / g2;
        float r2 = g0 / h;
        float lo = min(r1, r2);
        float hi = max(r1, r2);
        s = lo >= 0.0 ? lo : hi;
    }
    return s >= 0.0 && s <= s_max ? s : -1.0;
}

// The first crossing of the ray p + t r (view-relative) with the surface the
// probe stored. That surface is the inverse of its depth along the face's
// axis (0: the sky), bilinear between texel centres: exact on any plane (the
// inverse depth is linear in the face's coordinates), and linear past the
// outermost centres, so that two faces agree on a plane where they meet.
// Coarse levels bound that surface from below (the min of each texel's
// neighbourhood, with a margin for the interpolation): where the ray stays
// nearer than the bound over a texel's whole cone it skips the cone, else it
// refines. At the finest level it walks the cells between texel centres:
// inside one the surface is one bilinear patch of the inverse depth w(u, v),
// and with the ray's depth z(t) and cell coordinates u = U(t) / z(t),
// v = V(t) / z(t) (U, V and z linear in t) the ray meets it where
// z - z^2 w = 0, a quadratic in t: solved, not searched, so a ray that grazes
// a patch between two samples is not missed. A crossing in a cell the
// conversion did not find smooth is on no real surface (what the ray meets
// there was hidden from the probe centre), and the march cannot answer; nor
// where the ray starts behind the stored surface.
March hybrid_march(Draw d, vec3 p, vec3 r) {
    vec3 x = p - d.probe.xyz;
    if (!(dot(r, r) > 1e-24)) {
        return March(MARCH_UNKNOWN, r, WHY_STEPS);
    }
    int first_layer = int(d.box_min.w) * 6;
    int max_layers = textureSize(distances, 0).z / 2;
    int base = d.params.w;
    // Cones up to four levels above the base (16x16 texels): wider ones skip
    // little (their min is whatever is nearest in a sixteenth of a face or
    // more) and every skip climbs a level and every miss descends one.
    // Interleaved at 320x240, ssaa 2, cube 128, still probe (median GPU ms
    // per frame): default 89.0 against 115.6 with every level up to 1x1,
    // room 104.3 against 141.5; the same pictures. (The march once had to
    // stop two levels above the base: rays meeting the floor near the
    // horizon passed as sky. That was lavapipe's textureSize with a varying
    // level, level_side, not the bounds.)
    int top = min(textureQueryLevels(distances) - 1, base + 4);
    int level = top;
    float beyond = frame.scene.y * 1.01; // nothing is stored farther from the centre
    int base_side = level_side(base);
    // The interpolated surface's distance differs from its texels' by the
    // change of |(a, b, 1)| over a cell and a half, under 3 base texels.
    float margin = 4.0 / float(base_side);
    float t = 0.0;
    for (int i = 0; i < 384; ++i) {
        vec3 q = x + r * t;
        float here = length(q);
        if (here > beyond) {
            return March(MARCH_SKY, r, 0);
        }
        int f = cube_face(q);
        float z0 = dot(FACE_M[f], q);
        vec2 ab = vec2(dot(FACE_A[f], q), dot(FACE_B[f], q)) / z0;
        vec2 lo;
        vec2 hi;
        ivec2 cell;
        int side = level_side(level);
        if (level > base) {
            // A texel's cone.
            cell = clamp(ivec2(floor((ab * 0.5 + 0.5) * float(side))), ivec2(0), ivec2(side - 1));
            lo = vec2(cell) / float(side) * 2.0 - 1.0;
            hi = vec2(cell + 1) / float(side) * 2.0 - 1.0;
        } else {
            // A cell between four texel centres, out to the face's edge
            // at its borders.
            cell = clamp(ivec2(floor((ab * 0.5 + 0.5) * float(side) - 0.5)), ivec2(0), ivec2(side - 2));
            lo = mix((vec2(cell) + 0.5) / float(side) * 2.0 - 1.0, vec2(-1.0), equal(cell, ivec2(0)));
            hi = mix((vec2(cell) + 1.5) / float(side) * 2.0 - 1.0, vec2(1.0), equal(cell, ivec2(side - 2)));
        }
        // Where the ray leaves the cone: its four side planes pass through
        // the centre.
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
        int layer = first_layer + f;
        if (level > base) {
            float dmin = texelFetch(distances, ivec3(cell, layer), level).r * (1.0 - margin);
            float dmax = texelFetch(distances, ivec3(cell, layer + max_layers), level).r * (1.0 + margin);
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
        // The cell's patch: inverse depths at its four centres.
        vec4 w = cell_inverse_depths(cell, layer, level);
        bool smooth_cell = texelFetch(distances, ivec3(cell, layer + max_layers), level).r >= 0.0;
        // u = k a + u0 (0 and 1 at the cell's centres), and so for v.
        float k = 0.5 * float(side);
        vec2 uv0 = vec2(k - 0.5) - vec2(cell);
        float zd = dot(FACE_M[f], r);
        vec2 UV0 = k * ab * z0 + uv0 * z0;
        vec2 UVd = k * vec2(dot(FACE_A[f], r), dot(FACE_B[f], r)) + uv0 * zd;
        float e1 = w.y - w.x;
        float e2 = w.z - w.x;
        float e3 = w.x - w.y - w.z + w.w;
        // G(s) = z - z^2 w(u, v) along q + r s: the sign of 1 - z w.
        float g0 = z0 - (w.x * z0 * z0 + e1 * UV0.x * z0 + e2 * UV0.y * z0 + e3 * UV0.x * UV0.y);
        float g1 = zd - (2.0 * w.x * z0 * zd + e1 * (UV0.x * zd + UVd.x * z0) + e2 * (UV0.y * zd + UVd.y * z0) +
                         e3 * (UV0.x * UVd.y + UVd.x * UV0.y));
        float g2 = -(w.x * zd * zd + e1 * UVd.x * zd + e2 * UVd.y * zd + e3 * UVd.x * UVd.y);
        float s_hit;
        if (g0 <= 0.0) {
            // Behind the surface where the cell begins. At the start the ray
            // left the mirror behind what the probe saw; later, the cell
            // before ended in front: the surface was crossed where two faces
            // (or a bound and the surface) meet.
            if (t == 0.0) {
                return March(MARCH_UNKNOWN, q, WHY_BEHIND);
            }
            s_hit = 0.0;
        } else {
            s_hit = first_root(g0, g1, g2, t_out - t);
        }
        if (s_hit >= 0.0) {
            vec3 h = q + r * s_hit;
            return smooth_cell ? March(MARCH_HIT, h, 0) : March(MARCH_UNKNOWN, h, WHY_SILHOUETTE);
        }
        t = next;
        level = min(level + 1, top);
    }
    return March(MARCH_UNKNOWN, x + r * t, WHY_STEPS);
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
// Lookup "hybrid" writes TRACED_HYBRID + March.why for the pixels it traced.
const float TRACED_HYBRID = 3.0;
float g_lookup = 0.0;

// The roughness of the mirror being shaded: the probe is read through its
// prefiltered levels at the lobe's centre direction (what each lookup's
// parallax correction finds for the mirror direction), and a rough mirror
// is never traced.
float g_roughness = 0.0;

#if defined(DEFER_TRACE)
// The ray reflection() left to the trace pass, if any (its pixel and weight
// are filled in by defer_ray).
bool g_defer = false;
Ray g_deferred;

// Appends the deferred ray with the mirror's `weight` for the trace pass, and
// returns what this fragment adds now: nothing (the trace pass writes the
// pixel), or, where the list is full, the ray traced here. The fragment's
// alpha then holds the flag plus 8 (index + 1), which the trace pass checks
// to know the pixel still holds this fragment.
vec3 defer_ray(vec3 weight) {
    uint i = atomicAdd(ray_count, 1u);
    if (i >= uint(rays.length())) {
        return weight * trace_radiance(g_deferred.origin.xyz, g_deferred.direction.xyz,
                                       floatBitsToInt(g_deferred.origin.w));
    }
    atomicMax(ray_groups[0], i / uint(TRACE_LOCAL_SIZE) + 1u);
    uvec2 px = uvec2(gl_FragCoord.xy);
    g_deferred.pixel = uvec4(px.x | (px.y << 16), floatBitsToUint(weight));
    rays[i] = g_deferred;
    g_lookup += 8.0 * float(i + 1u);
    return vec3(0.0);
}
#endif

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
                g_lookup = TRACED_HYBRID + float(m.status == MARCH_UNKNOWN ? m.why : WHY_MIRROR);
#if defined(DEFER_TRACE)
                g_deferred = Ray(vec4(p + n * ray_offset(p), intBitsToFloat(int(d.probe.w))), vec4(r, g_lookup), uvec4(0));
                g_defer = true;
                return vec3(0.0);
#else
                return trace_radiance(p + n * ray_offset(p), r, int(d.probe.w));
#endif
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
            vec3 weight = mirror_reflectance(m, cos_v);
            c = weight * reflection(d, v_position, n, r);
#if defined(DEFER_TRACE)
            if (g_defer) {
                c = defer_ray(weight);
            }
#endif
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
