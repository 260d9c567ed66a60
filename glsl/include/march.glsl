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

// The inverse of face_coords: the vector whose coordinates on face f are c.
vec3 face_vector(int f, vec3 c) {
    float s = (f & 1) == 0 ? 1.0 : -1.0;
    if (f < 2) {
        return vec3(s * c.z, -c.y, -s * c.x);
    }
    if (f < 4) {
        return vec3(c.x, s * c.z, s * c.y);
    }
    return vec3(s * c.x, -c.y, s * c.z);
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
// It passed behind a surface the probe saw in front, into what its centre
// could not see (at a depth jump; glsl/include/march.glsl's jump_cell).
const int WHY_HIDDEN = 4;
// It met a stored surface, but the probe's texels there are wider than
// frame.scene.w of the pixel's reflected footprint: the probe would blur
// what the ray sees (probe_too_coarse). 3 + WHY_COARSE = 8 is the largest
// flag owned_flag (rays.glsl) can carry.
const int WHY_COARSE = 5;
// A hit's March.why: 0, or HIT_AT_OUTLINE where it met a surface in a cell
// where the depth jumps (jump_cell), whose outline the probe knows to half a
// texel.
const int HIT_AT_OUTLINE = 1;

struct March {
    int status;
    // Where to read the probe's colour.
    vec3 dir;
    int why;
    // MARCH_HIT: where the ray met the stored surface (relative to the
    // centre, like dir, which a hit at a depth jump moves off it: onto_side).
    vec3 at;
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

// The real roots of c.x + c.y s + c.z s^2, in order, computed without
// cancellation; -1 in place of each missing one (none where the
// discriminant is negative, one where the quadratic is linear on
// [0, s_max]).
vec2 quadratic_roots(vec3 c, float s_max) {
    if (abs(c.z) <= 1e-12 * (abs(c.y) + abs(c.x) / max(s_max, 1e-30))) {
        if (c.y == 0.0) {
            return vec2(-1.0);
        }
        float s = -c.x / c.y;
        return vec2(min(s, -1.0), max(s, -1.0));
    }
    float disc = c.y * c.y - 4.0 * c.z * c.x;
    if (disc < 0.0) {
        return vec2(-1.0);
    }
    float h = -0.5 * (c.y + (c.y >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
    if (h == 0.0) {
        return vec2(-1.0);
    }
    float r1 = h / c.z;
    float r2 = c.x / h;
    return vec2(min(r1, r2), max(r1, r2));
}

// Where in [0, s_max] the quadratic g0 + g1 s + g2 s^2 (g0 > 0) first
// reaches zero; -1 where it stays positive.
float first_root(float g0, float g1, float g2, float s_max) {
    vec2 r = quadratic_roots(vec3(g0, g1, g2), s_max);
    float s = r.x >= 0.0 ? r.x : r.y;
    return s >= 0.0 && s <= s_max ? s : -1.0;
}

// The ray q + r s inside one cell of a face: its depth z0 + zd s along the
// face's axis and its cell coordinates times that depth, UV0 + UVd s
// (u = U / z, v = V / z, 0 and 1 at the cell's texel centres).
struct Segment {
    float z0;
    float zd;
    vec2 UV0;
    vec2 UVd;
};

// z^2 c(u, v) along the segment, for c bilinear between the cell's corner
// values (c.x at (0, 0), c.y at (1, 0), c.z at (0, 1), c.w at (1, 1)): the
// coefficients of a quadratic in s.
vec3 patch_z2(vec4 c, Segment g) {
    float e1 = c.y - c.x;
    float e2 = c.z - c.x;
    float e3 = c.x - c.y - c.z + c.w;
    return vec3(c.x * g.z0 * g.z0 + e1 * g.UV0.x * g.z0 + e2 * g.UV0.y * g.z0 + e3 * g.UV0.x * g.UV0.y,
                2.0 * c.x * g.z0 * g.zd + e1 * (g.UV0.x * g.zd + g.UVd.x * g.z0) +
                    e2 * (g.UV0.y * g.zd + g.UVd.y * g.z0) + e3 * (g.UV0.x * g.UVd.y + g.UVd.x * g.UV0.y),
                c.x * g.zd * g.zd + e1 * g.UVd.x * g.zd + e2 * g.UVd.y * g.zd + e3 * g.UVd.x * g.UVd.y);
}

// The ratio of inverse depths past which two neighbouring corners of a cell
// lie on two surfaces, one in front of the other (a 15% jump in depth).
const float JUMP_RATIO = 1.15;

// Whether a cell that is not smooth holds a depth jump between two surfaces
// and nothing else: its corners' inverse depths (0: the sky), in order, have
// one gap wider than JUMP_RATIO and the others narrower (three surfaces, or a
// crease, are not split). `near` flags the corners on the nearer side.
bool jump_split(vec4 w, out vec4 near) {
    // Sorted, nearest (largest inverse depth) first.
    vec4 a = vec4(max(w.x, w.y), min(w.x, w.y), max(w.z, w.w), min(w.z, w.w));
    vec4 b = vec4(max(a.x, a.z), min(a.x, a.z), max(a.y, a.w), min(a.y, a.w));
    vec4 s = vec4(b.x, max(b.y, b.z), min(b.y, b.z), b.w);
    vec3 upper = s.xyz;
    vec3 lower = s.yzw;
    // upper > lower * ratio, written without dividing by the sky's zero.
    bvec3 gap = greaterThan(upper, lower * JUMP_RATIO);
    int gaps = int(gap.x) + int(gap.y) + int(gap.z);
    float threshold = gap.x ? lower.x : (gap.y ? lower.y : lower.z);
    near = vec4(greaterThan(w, vec4(threshold)));
    return gaps == 1;
}

// The surface on one side of a jump: the kept corners' values, and at each
// other corner the mean of its kept edge neighbours (or, where it has none,
// the kept corner across the diagonal).
vec4 extend_side(vec4 c, vec4 keep) {
    vec4 kc = c * keep;
    vec4 sum = vec4(kc.y + kc.z, kc.x + kc.w, kc.x + kc.w, kc.y + kc.z);
    vec4 n = vec4(keep.y + keep.z, keep.x + keep.w, keep.x + keep.w, keep.y + keep.z);
    vec4 filled = mix(c.wzyx, sum / max(n, vec4(1.0)), step(vec4(0.5), n));
    return mix(filled, c, keep);
}

// The roots of c.x + c.y s + c.z s^2 in (0, s_max), in order; s_max where
// there are fewer.
vec2 roots_in(vec3 c, float s_max) {
    vec2 r = quadratic_roots(c, s_max);
    r.x = r.x > 0.0 && r.x < s_max ? r.x : s_max;
    r.y = r.y > 0.0 && r.y < s_max ? r.y : s_max;
    return vec2(min(r.x, r.y), max(r.x, r.y));
}

// A hit at h (face f, cell coordinates u = k a + uv0.x, v = k b + uv0.y) on
// one side of a jump, moved within the cell to the nearest place where the
// bilinear weights of the corners off that side (keep 0) are all zero: the
// colour sampled there is that side's own, not blended across the outline
// as it would be where the ray met it. Its depth along the face's axis kept.
vec3 onto_side(vec3 h, int f, float k, vec2 uv0, vec4 keep) {
    vec3 c = face_coords(f, h);
    vec2 uv = clamp((c.xy / c.z) * k + uv0, 0.0, 1.0);
    // The corners (0, 0), (1, 0), (0, 1), (1, 1): an edge u = 0 holds x, z.
    bvec4 edge_kept = bvec4(keep.x + keep.z == 2.0, keep.y + keep.w == 2.0, keep.x + keep.y == 2.0,
                            keep.z + keep.w == 2.0); // u = 0, u = 1, v = 0, v = 1
    float best = 1e30;
    vec2 to = uv;
    for (int i = 0; i < 4; ++i) {
        vec2 e = i == 0 ? vec2(0.0, uv.y) : (i == 1 ? vec2(1.0, uv.y) : (i == 2 ? vec2(uv.x, 0.0) : vec2(uv.x, 1.0)));
        float dist = distance(e, uv);
        if (edge_kept[i] && dist < best) {
            best = dist;
            to = e;
        }
    }
    for (int i = 0; i < 4; ++i) {
        vec2 corner = vec2(float(i & 1), float(i >> 1));
        float dist = distance(corner, uv);
        if (keep[i] > 0.5 && dist < best) {
            best = dist;
            to = corner;
        }
    }
    return face_vector(f, vec3((to - uv0) / k, 1.0) * c.z);
}

March jump_cell(Segment seg, vec4 w, vec4 near, vec3 q, vec3 r, float s_max, bool at_start, int f, float k, vec2 uv0,
               inout bool grazed) {
    vec3 z = vec3(seg.z0, seg.zd, 0.0);
    vec3 g_near = z - patch_z2(extend_side(w, near), seg);
    vec3 g_far = z - patch_z2(extend_side(w, vec4(1.0) - near), seg);
    vec3 m = patch_z2(near - 0.5, seg);
    vec2 split = roots_in(m, s_max);
    bool near_side = m.x > 0.0 || (m.x == 0.0 && m.y > 0.0);
    float sa = 0.0;
    for (int i = 0; i < 3; ++i) {
        float sb = i == 0 ? split.x : (i == 1 ? split.y : s_max);
        if (sb > sa || i == 0) {
            vec3 g = near_side ? g_near : g_far;
            float ga = g.x + (g.y + g.z * sa) * sa;
            if (ga <= 0.0) {
                if (at_start && sa == 0.0) {
                    return March(MARCH_UNKNOWN, q, WHY_BEHIND, q);
                }
                if (near_side) {
                    return March(MARCH_UNKNOWN, q + r * sa, WHY_HIDDEN, q + r * sa);
                }
                return March(MARCH_HIT, onto_side(q + r * sa, f, k, uv0, vec4(1.0) - near), HIT_AT_OUTLINE, q + r * sa);
            }
            float s = first_root(ga, g.y + 2.0 * g.z * sa, g.z, sb - sa);
            if (s >= 0.0) {
                vec4 keep = near_side ? near : vec4(1.0) - near;
                vec3 h = q + r * (sa + s);
                return March(MARCH_HIT, onto_side(h, f, k, uv0, keep), HIT_AT_OUTLINE, h);
            }
            // On the far side, behind the near surface carried across the
            // cell: the ray passes the near one's outline, which is known to
            // a texel, at or past its depth, so it may have met its edge.
            if (!near_side) {
                float gn_a = g_near.x + (g_near.y + g_near.z * sa) * sa;
                float gn_b = g_near.x + (g_near.y + g_near.z * sb) * sb;
                grazed = grazed || min(gn_a, gn_b) <= 0.0;
            }
        }
        // Each root of the labels' quadratic changes the side, a double one
        // (an empty interval) twice.
        if (i < 2 && sb < s_max) {
            near_side = !near_side;
        }
        sa = max(sa, sb);
    }
    return March(MARCH_SKY, r, 0, r);
}

// Where the ray x + t r (x relative to the probe centre, inside the scene)
// leaves the scene's bounds for good, with a margin of 1e-3 scene diagonals:
// with lookup "hybrid" a mirror's box_min and box_max hold the bounds of
// every object (view-relative; src/render/frame/data.rs). Whatever the ray
// passes behind out there, the probe's centre not seeing it, is empty.
float scene_exit(Draw d, vec3 x, vec3 r) {
    vec3 pad = vec3(1e-3 * frame.scene.y);
    vec3 lo = d.box_min.xyz - d.probe.xyz - pad;
    vec3 hi = d.box_max.xyz - d.probe.xyz + pad;
    vec3 safe = mix(vec3(1e-30), r, greaterThan(abs(r), vec3(1e-30)));
    vec3 far_t = max((lo - x) / safe, (hi - x) / safe);
    return max(min(min(far_t.x, far_t.y), far_t.z), 0.0);
}

// The march's answer where the ray q + r s leaves the scene's bounds (s = 0
// at the cell's start): past them it meets nothing, so what it passes behind
// there is empty and the environment is the answer, as far as the march
// found no crossing before. But the march can miss a crossing where two
// faces (or a bound and the surface) meet, and catches it in a later cell,
// where the ray starts behind the stored surface; and an outline is known to
// a texel. So where the ray is behind, here, the near surface of a depth
// jump (extended over the cell), the interpolated surface of a smooth cell,
// or any corner of any other cell, it is traced as "passed behind a
// surface", not answered. Never a hit: a ray the probe's centre saw pass
// behind a surface out here has passed it, not met it.
// So too where, on its way, the ray passed an outline at or past the near
// surface's depth (jump_cell's `grazed`): it may have met that edge.
March exit_answer(Segment seg, vec4 w, vec4 near, bool jump, bool smooth_cell, float margin, vec3 q, vec3 r,
                  bool grazed) {
    bool behind;
    if (grazed) {
        behind = true;
    } else if (jump) {
        // On either side: the outline between the two is only known to
        // within a texel, and a ray past the far side's may meet the near
        // surface's edge.
        behind = seg.z0 - patch_z2(extend_side(w, near), seg).x <= 0.0;
    } else if (smooth_cell) {
        behind = seg.z0 - patch_z2(w, seg).x <= 0.0;
    } else {
        behind = seg.z0 * max(max(w.x, w.y), max(w.z, w.w)) * (1.0 + margin) >= 1.0;
    }
    return behind ? March(MARCH_UNKNOWN, q, WHY_HIDDEN, q) : March(MARCH_SKY, r, 0, r);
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
// a patch between two samples is not missed. A cell the conversion did not
// find smooth is split where its depth jumps (jump_cell): the ray meets the
// near surface or the far one, or passes behind the near one into what the
// probe centre could not see, where the march cannot answer. In a cell that
// is neither smooth nor one jump (a crease, three surfaces) a crossing is on
// no surface known, and the march cannot answer; nor where the ray starts
// behind the stored surface.
// With `to_bounds` it stops where the ray leaves the scene's bounds
// (scene_exit, exit_answer).
March hybrid_march(Draw d, vec3 p, vec3 r, bool to_bounds) {
    vec3 x = p - d.probe.xyz;
    if (!(dot(r, r) > 1e-24)) {
        return March(MARCH_UNKNOWN, r, WHY_STEPS, r);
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
    // A rough mirror's lobe is wider than its ray: it marches only to pick
    // its band's distance and direction, and past the bounds, as before
    // them, the place the ray passed behind is the better direction to
    // sample its blur in (stopping there measured 0.35 dB further from the
    // reference inside default's mirror at roughness 0.3).
    float t_leave = to_bounds ? scene_exit(d, x, r) : 3.0e38;
    bool grazed = false;
    float t = 0.0;
    for (int i = 0; i < 384; ++i) {
        vec3 q = x + r * t;
        float here = length(q);
        if (here > beyond) {
            return March(MARCH_SKY, r, 0, r);
        }
        // Where the ray leaves the scene's bounds the march ends (exit_answer).
        bool at_exit = t >= t_leave;
        if (at_exit) {
            level = base;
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
        if (!at_exit) {
            // The march stops at the bounds to look where it is.
            next = min(next, t_leave);
        }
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
        Segment seg = Segment(z0, zd, k * fq.xy + uv0 * z0, k * fr.xy + uv0 * zd);
        vec4 near;
        bool jump = !smooth_cell && jump_split(w, near);
        if (at_exit) {
            return exit_answer(seg, w, near, jump, smooth_cell, margin, q, r, grazed);
        }
        // Past the scene's bounds the ray meets nothing (a surface the
        // interpolation extends out there is not one).
        float s_max = min(t_out, t_leave) - t;
        if (jump) {
            // A depth jump: two surfaces, split where the corners' labels
            // interpolate to a half.
            March m = jump_cell(seg, w, near, q, r, s_max, t == 0.0, f, k, uv0, grazed);
            if (m.status != MARCH_SKY) {
                return m;
            }
        } else {
            // G(s) = z - z^2 w(u, v) along q + r s: the sign of 1 - z w.
            vec3 g = vec3(z0, zd, 0.0) - patch_z2(w, seg);
            float s_hit;
            if (g.x <= 0.0) {
                // Behind the surface where the cell begins. At the start the ray
                // left the mirror behind what the probe saw; later, the cell
                // before ended in front: the surface was crossed where two faces
                // (or a bound and the surface) meet.
                if (t == 0.0) {
                    return March(MARCH_UNKNOWN, q, WHY_BEHIND, q);
                }
                s_hit = 0.0;
            } else {
                s_hit = first_root(g.x, g.y, g.z, s_max);
            }
            if (s_hit >= 0.0) {
                vec3 h = q + r * s_hit;
                return smooth_cell ? March(MARCH_HIT, h, 0, h) : March(MARCH_UNKNOWN, h, WHY_SILHOUETTE, h);
            }
        }
        t = next;
        level = min(level + 1, top);
    }
    return March(MARCH_UNKNOWN, x + r * t, WHY_STEPS, x + r * t);
}

// A pixel's ray cone, for probe_too_coarse: x, the pixel's angle (its
// footprint at the mirror point p is |p| x, with p relative to the eye); y,
// how fast the reflected ray's footprint grows along it (the spread of its
// direction across a pixel, curvature included); y < 0: none known, and the
// test passes. The march list carries it as two half floats (pack_cone),
// scaled so that a pixel's angle stays a normal half at any output size
// (2^-24 radians and up); the main pass rounds its own the same way
// (round_cone), so that marching in place and in the march pass agree.
const float CONE_SCALE = 1024.0;

uint pack_cone(vec2 cone) {
    return packHalf2x16(cone * CONE_SCALE);
}

vec2 unpack_cone(uint bits) {
    return unpackHalf2x16(bits) / CONE_SCALE;
}

vec2 round_cone(vec2 cone) {
    return unpack_cone(pack_cone(cone));
}

// The cone of a ray that met its own mirror on the way from p0 to p, where
// it now leaves: as wide as it has grown over the straight line between
// (the path is no shorter), with its spread as it was. Exact for flat
// parts (the corner's wings); at a curved one the spread changes, and the
// test then errs as the estimate does.
vec2 cone_after_self(vec2 cone, vec3 p0, vec3 p) {
    return vec2((length(p0) * cone.x + length(p - p0) * cone.y) / max(length(p), 1e-30), cone.y);
}

// Whether the probe is too coarse for a march's hit: the texel there, whose
// width at a point q of the cube is 2 max|q_i| / side at most, is wider than
// frame.scene.w times the pixel's footprint at the hit (|p| cone.x + t cone.y
// at t along the ray), and what the probe shows about it changes within a
// texel (`seen` against the probe a texel away along each of the face's
// axes): the probe would show a blur of what the traced ray sees sharp, as
// on a flat mirror beside the checkered floor it magnifies. Where nothing
// changes, the blur is what the ray would see.
// COARSE_CHANGE is that change's least, in the square roots of the
// radiance (about a gamma 2 encoding: an edge's step counts alike in dark
// and bright); at 160x120, ssaa 4, texel_pixels 1.5, the corner traced
// 26.6% of its mirror pixels with any change counted and 6.2% with this,
// obj's mirror cube 63.6% and 37.7%, in-mirror PSNR within 0.03 dB (README,
// "Where the probe is too coarse").
// At an outline (a hit in a cell where the depth jumps, HIT_AT_OUTLINE),
// whose place the probe knows to half a texel, OUTLINE_SHARE of that width
// is enough: env_color at cube 128 went from 52.02 to 53.26 dB (trace
// 53.22), tracing 1.06% of its mirror against 0.65%; a sixth measured
// 53.20, and the room at cube 256 fell 38.30 -> 38.18.
const float COARSE_CHANGE = 1.0 / 32.0;
const float OUTLINE_SHARE = 1.0 / 3.0;

bool probe_too_coarse(Draw d, March m, vec3 p, vec3 r, vec2 cone, vec4 seen) {
    float limit = frame.scene.w;
    // A mirror that may see itself but does not trace itself: a traced ray
    // would show it in itself, which the rest of its picture leaves out.
    if (m.status != MARCH_HIT || cone.y < 0.0 || limit <= 0.0 || d.self_bvh.z != 0) {
        return false;
    }
    float side = float(level_side(textureSize(distances, 0).x, d.params.w));
    vec3 h = abs(m.at);
    float texel = 2.0 * max(h.x, max(h.y, h.z)) / side;
    float t = max(dot(m.at - (p - d.probe.xyz), r), 0.0);
    // At an outline a third of the width is enough. Not wider (or no
    // footprint known, NaN): the probe answers.
    float share = m.why == HIT_AT_OUTLINE ? OUTLINE_SHARE : 1.0;
    if (!(texel > share * limit * (length(p) * cone.x + t * cone.y))) {
        return false;
    }
    int f = cube_face(m.dir);
    vec3 c = face_coords(f, m.dir);
    vec2 uv = c.xy / c.z;
    float step = 2.0 / side;
    vec3 root = sqrt(max(seen.rgb, vec3(0.0)));
    float change = 0.0;
    for (int k = 0; k < 4; ++k) {
        vec2 o = vec2(k == 0 ? step : k == 1 ? -step : 0.0, k == 2 ? step : k == 3 ? -step : 0.0);
        vec3 there = sample_probe4(d.params.y, d.params.w, face_vector(f, vec3(uv + o, 1.0))).rgb;
        vec3 diff = abs(sqrt(max(there, vec3(0.0))) - root);
        change = max(change, max(diff.x, max(diff.y, diff.z)));
    }
    return change > COARSE_CHANGE;
}

// What lookup "hybrid" flags a main-pass mirror ray whose march `m` met
// something (not the sky) with the probe reading `seen` there:
// TRACED_HYBRID + why, where the ray must be traced, or LOOKED_UP, where the
// probe answers. The one rule for the march pass (march_rays_main.glsl) and
// the main pass marching in place (mesh_fragment.glsl). Traced: where the
// march could not answer, where it met a mirror (whose look the probe stored
// for rays through its centre only: its faces mark mirrors with a negative
// alpha), and where the probe is too coarse for the pixel.
float hybrid_flag(Draw d, March m, vec4 seen, vec3 p, vec3 r, vec2 cone) {
    if (m.status == MARCH_UNKNOWN) {
        return TRACED_HYBRID + float(m.why);
    }
    if (seen.a < 0.0) {
        return TRACED_HYBRID + float(WHY_MIRROR);
    }
    if (probe_too_coarse(d, m, p, r, cone, seen)) {
        return TRACED_HYBRID + float(WHY_COARSE);
    }
    return LOOKED_UP;
}

#endif
