// Lookup "hybrid": the march through a probe's distance pyramid
// (hybrid_march), and the flags the main view writes in alpha for each mirror
// pixel. Shared by the main pass (glsl/include/mesh_fragment.glsl) and the
// march pass (glsl/march_rays.comp).
#ifndef MARCH_GLSL
#define MARCH_GLSL

#include "raster.glsl"

// What the main pass writes in alpha for a mirror: the probe answered, or the
// ray was traced (lookup "hybrid" counts these); 0 for every other surface.
const float LOOKED_UP = 1.0;
const float TRACED = 2.0;
// Lookup "hybrid" writes TRACED_HYBRID + March.why for the pixels it traced.
const float TRACED_HYBRID = 3.0;

// Lookup "hybrid". Vulkan's cube face selection: face f's coordinates are
// (dot(A, d), dot(B, d)) / dot(M, d), each in [-1, 1], with A, B and M
// signed axes (FACTS.md's table): face_coords gives (dot(A, v), dot(B, v),
// dot(M, v)) by swizzles rather than by indexing tables with a per-pixel face.
vec3 face_coords(int f, vec3 v) {
    float s = (f & 1) == 0 ? 1.0 : -1.0;
    if (f < 2) {
        return vec3(-s * v.z, -v.y, s * v.x);
    }
    if (f < 4) {
        return vec3(v.x, s * v.z, s * v.y);
    }
    return vec3(s * v.x, -v.y, s * v.z);
}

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

// The side of the distance pyramid's level `level`, from level 0's side
// `side0` (queried once, before the march's loop). Not textureSize with a
// varying level: on lavapipe (Mesa 25.0.7) that query inside the march's
// loop returned the next level's size at level 0 (64 for a 128 image) while
// the same query outside the loop gave 128; level 0's size shifted is exact
// (every level halves: cube sizes are powers of two).
int level_side(int side0, int level) {
    return max(side0 >> level, 1);
}

// The inverse depth (0: the sky) at texel i of `layer` in a level of `side`
// texels: |(a, b, 1)| at its centre over the distance stored there.
float inverse_depth(ivec2 i, int layer, int level, float side) {
    vec2 ab = (vec2(i) + 0.5) / side * 2.0 - 1.0;
    return sqrt(1.0 + dot(ab, ab)) / texelFetch(distances, ivec3(i, layer), level).r;
}

// The inverse depths of the cell whose first texel is i: (i), (i + x),
// (i + y), (i + x + y).
vec4 cell_inverse_depths(ivec2 i, int layer, int level, float side) {
    return vec4(inverse_depth(i, layer, level, side), inverse_depth(i + ivec2(1, 0), layer, level, side),
                inverse_depth(i + ivec2(0, 1), layer, level, side),
                inverse_depth(i + ivec2(1, 1), layer, level, side));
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
    ivec3 size0 = textureSize(distances, 0);
    int max_layers = size0.z / 2;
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
    int base_side = level_side(size0.x, base);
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
        // q and r in the face's frame: (a, b) scaled by the depth z, and z.
        vec3 fq = face_coords(f, q);
        vec3 fr = face_coords(f, r);
        float z0 = fq.z;
        vec2 ab = fq.xy / z0;
        vec2 lo;
        vec2 hi;
        ivec2 cell;
        int side = level_side(size0.x, level);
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
        // the centre, a - c z = 0 (b - c z = 0) for c each bound; measured
        // from q, so the exit is the least positive step s (t + s).
        vec4 num = vec4(fq.x - lo.x * z0, fq.x - hi.x * z0, fq.y - lo.y * z0, fq.y - hi.y * z0);
        vec4 den = vec4(fr.x - lo.x * fr.z, fr.x - hi.x * fr.z, fr.y - lo.y * fr.z, fr.y - hi.y * fr.z);
        float t_exit = 3.0e38;
        for (int k = 0; k < 4; ++k) {
            if (abs(den[k]) > 1e-30) {
                float sh = -num[k] / den[k];
                if (sh > 0.0) {
                    t_exit = min(t_exit, t + sh);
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
                // Inside the ball of radius dmin nothing in the cone is
                // stored: where the ray starts in it, it goes on to where it
                // leaves it (on this segment, as `there` is outside) before
                // the finer level looks.
                if (here < dmin) {
                    float qr = dot(q, r);
                    float rr = dot(r, r);
                    float disc = qr * qr - rr * (here * here - dmin * dmin);
                    t += max((sqrt(max(disc, 0.0)) - qr) / rr, 0.0);
                }
                level = here > dmax ? base : level - 1;
            }
            continue;
        }
        // The cell's patch: inverse depths at its four centres.
        vec4 w = cell_inverse_depths(cell, layer, level, float(side));
        bool smooth_cell = texelFetch(distances, ivec3(cell, layer + max_layers), level).r >= 0.0;
        // u = k a + u0 (0 and 1 at the cell's centres), and so for v.
        float k = 0.5 * float(side);
        vec2 uv0 = vec2(k - 0.5) - vec2(cell);
        float zd = fr.z;
        vec2 UV0 = k * fq.xy + uv0 * z0;
        vec2 UVd = k * fr.xy + uv0 * zd;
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

#endif
