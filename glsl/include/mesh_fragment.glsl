// Materials: unlit, lambert, and mirror (tint x what the reflected ray sees, no
// Fresnel). A mirror looks its probe up by `lookup` (a planar probe its own
// way, planar_reflection); with TRACE defined (the
// main pass of lookups "trace" and "hybrid") it can trace the ray instead. In
// probe faces alpha holds the distance from the view origin (in scene
// diagonals), which the
// distance lookup searches (negated on mirrors with "hybrid"); in the main
// view it says how a mirror pixel was shaded (LOOKED_UP, TRACED).
#include "raster.glsl"
#include "march.glsl"
#if defined(SELF_TRACE)
#include "self_trace.glsl"
#endif
#if defined(TRACE)
#include "trace.glsl"
#if defined(DEFER_TRACE)
#include "rays.glsl"
// Fragments run before the depth test would have culled them, so that a
// fragment that appends a ray is one the depth test kept (a nearer one may
// still cover it later: the march and trace passes check the pixel still
// holds it).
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

// How far along its ray from the mirror box_direction or
// distance_direction found what it shows; -1 where it found nothing (the
// sky, or lookup "infinite"). Rough mirrors pick their prefiltered band by
// it (band_roughness; hybrid passes its march's own distance).
float g_hit_t = -1.0;

// Parallax correction: where the reflected ray from p leaves the proxy box,
// seen from the probe centre. Outside the box (or on no exit) the direction alone.
vec3 box_direction(Draw d, vec3 p, vec3 r) {
    vec3 safe = mix(vec3(1e-30), r, greaterThan(abs(r), vec3(1e-30)));
    vec3 t1 = (d.box_min.xyz - p) / safe;
    vec3 t2 = (d.box_max.xyz - p) / safe;
    vec3 far_t = max(t1, t2);
    float t = min(min(far_t.x, far_t.y), far_t.z);
    if (t > 0.0) {
        g_hit_t = t;
        return p + r * t - d.probe.xyz;
    }
    return r;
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
            g_hit_t = t0 + (t1 - t0) * f0 / (f0 - f1);
            return x + r * g_hit_t;
        }
        t0 = t1;
        f0 = f1;
    }
    return r;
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

float g_lookup = 0.0;

// Rough mirrors near what they reflect (issue 21): the roughness of the
// prefiltered band to read at `hit` (relative to the probe centre), found
// `t` along the ray from the mirror (-1: nothing found). The mirror's lobe
// spreads over what it reflects in proportion to t; the band was filtered
// as seen from the probe centre, |hit| away. So the band's roughness is the
// mirror's scaled by t / |hit|, at most the mirror's own: sharp at a
// contact, the mirror's where the hit is as far from the mirror as from the
// centre. This is the distance-based roughness of Lagarde & de Rousiers,
// "Moving Frostbite to PBR" (2014), linear in roughness. Measured on the
// default scene (160x120, ssaa 4, cube 128, against 256 spp, in the
// mirror, lookup "distance"): linear 30.7 / 30.7 dB at roughness 0.3 /
// 0.6; alpha scaled instead (roughness by the square root) 29.1 / 32.7 dB.
float band_roughness(float roughness, vec3 hit, float t) {
    if (t < 0.0) {
        return roughness;
    }
    return roughness * min(t / max(length(hit), 1e-30), 1.0);
}

// The roughness of the mirror being shaded: the probe is read through its
// prefiltered levels at the lobe's centre direction (what each lookup's
// parallax correction finds for the mirror direction), and a rough mirror
// is never traced.
float g_roughness = 0.0;

// The reflections a ray traced from this mirror may still make: the draw's,
// less what the mirror spent on itself (self_trace.glsl).
int g_left = 0;

// The mirror pixel's ray cone (march.glsl's pack_cone says what it holds),
// for the test that its probe is too coarse (probe_too_coarse); none
// outside the main pass's mirrors.
vec2 g_cone = vec2(0.0, -1.0);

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
    g_deferred.pixel = uvec4(pack_pixel(uvec2(gl_FragCoord.xy)), floatBitsToUint(weight));
    uint i;
    if (!append_ray(g_deferred, i)) {
        return weight * trace_radiance(g_deferred.origin.xyz, g_deferred.direction.xyz,
                                       floatBitsToInt(g_deferred.origin.w));
    }
    g_lookup = owned_flag(g_lookup, i);
    return vec3(0.0);
}

// The mirror's weight (what main() multiplies the reflection by), for the
// march list.
vec3 g_weight = vec3(0.0);

// Lists the mirror ray p + t r (normal n) of the draw being shaded for the
// march pass (glsl/march_rays.comp), which marches it with the probe's
// pyramid and writes the pixel, or lists it in turn for the trace pass. The
// fragment then adds nothing and its alpha holds LOOKED_UP plus 8 (index + 1),
// which the march pass checks to know the pixel still holds it. False where
// the list is full: the fragment marches here.
bool defer_march(vec3 p, vec3 n, vec3 r) {
    MarchRay ray = MarchRay(vec4(p, intBitsToFloat(int(pc.draw_index))), vec4(r, uintBitsToFloat(pack_cone(g_cone))),
                            vec4(n, intBitsToFloat(g_left)),
                            uvec4(pack_pixel(uvec2(gl_FragCoord.xy)), floatBitsToUint(g_weight)));
    uint i;
    if (!append_march(ray, i)) {
        return false;
    }
    g_lookup = owned_flag(LOOKED_UP, i);
    return true;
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
#if defined(DEFER_TRACE)
            // The march pass marches it, with every SIMD lane busy (here the
            // mirror's small triangles leave most of them idle).
            if (g_roughness == 0.0 && defer_march(p, n, r)) {
                return vec3(0.0);
            }
#endif
            March m = hybrid_march(d, p, r, g_roughness == 0.0);
            if (m.status == MARCH_SKY) {
                // Nothing stored is met: the environment itself, at its own
                // resolution rather than the probe's (rough: the probe's blur).
                return g_roughness > 0.0 ? sample_rough(slot, d.params.w, r, g_roughness) : env_radiance(r);
            }
            vec4 seen = sample_probe4(slot, d.params.w, m.dir);
            if (g_roughness > 0.0) {
                // Only a crossing says how far the ray went; where the
                // march could not answer, the mirror's own band.
                float t = m.status == MARCH_HIT ? dot(m.at - (p - d.probe.xyz), r) : -1.0;
                return sample_rough(slot, d.params.w, m.dir, band_roughness(g_roughness, m.dir, t));
            }
#if defined(TRACE)
            // Only where the probe cannot answer (main pass; probe passes keep
            // the march's guess, see README): march.glsl's hybrid_flag.
            float flag = hybrid_flag(d, m, seen, p, r, g_cone);
            if (flag != LOOKED_UP) {
                g_lookup = flag;
#if defined(DEFER_TRACE)
                g_deferred = Ray(vec4(p + n * ray_offset(p), intBitsToFloat(g_left)), vec4(r, g_lookup), uvec4(0));
                g_defer = true;
                return vec3(0.0);
#else
                return trace_radiance(p + n * ray_offset(p), r, g_left);
#endif
            }
#endif
            return seen.rgb;
        }
        return sample_rough(slot, d.params.w, dir, band_roughness(g_roughness, dir, g_hit_t));
    }
#if defined(TRACE)
    if (slot == REFLECT_TRACE) {
        g_lookup = TRACED;
        return trace_radiance(p + n * ray_offset(p), r, g_left);
    }
#endif
    // No probe yet (bounces 0, a probe's first round): the environment, over
    // the lobe of a rough mirror.
    return g_roughness > 0.0 ? env_prefiltered(r, g_roughness) : env_radiance(r);
}

void main() {
    Draw d = draws[pc.draw_index];
    Material m = materials[d.params.x];
    vec3 n = normalize(v_normal);
    vec3 c;
    if (m.params.x == MATERIAL_MIRROR) {
        // The view origin is the eye, so the view vector is the position itself.
        vec3 v = normalize(v_position);
        vec3 r = reflect(v, n);
        float cos_v = dot(-v, n);
        // The pixel's ray cone (g_cone), here where every fragment of the
        // draw takes this branch, rounded as the march list carries it.
        g_cone = round_cone(vec2(max(length(dFdx(v)), length(dFdy(v))), max(length(dFdx(r)), length(dFdy(r)))));
        g_roughness = intBitsToFloat(m.params.w);
        if (g_roughness > 0.0) {
            // Split sum: the prefiltered radiance times the directional
            // albedo, F0 A + B with Fresnel, tint (A + B) without.
            c = rough_albedo(m, cos_v, g_roughness) * reflection(d, v_position, n, dominant_direction(n, r, g_roughness));
        } else {
            vec3 weight = mirror_reflectance(m, cos_v);
            vec3 p = v_position;
            vec3 leave = n;
            g_left = int(d.probe.w);
#if defined(SELF_TRACE)
            if (d.self_bvh.x >= 0) {
                g_left = d.self_bvh.y;
            }
            int before = g_left;
#if defined(DEFER_TRACE)
            // The march pass follows the ray through the mirror itself
            // before it marches, with every SIMD lane busy; only where the
            // list is full does the fragment do it here.
            g_weight = weight;
            bool listed = d.params.y >= 0 && d.params.z == LOOKUP_HYBRID && defer_march(p, leave, r);
            if (listed) {
                c = vec3(0.0);
            } else
#endif
            if (!self_reflect(d, m, p, leave, r, weight, g_left)) {
                // A self-hit with no reflection left shows the environment.
                g_lookup = LOOKED_UP;
                c = weight * env_radiance(r);
            } else
#endif
            {
#if defined(DEFER_TRACE)
                g_weight = weight;
#endif
#if defined(SELF_TRACE)
                if (g_left != before) {
                    g_cone = cone_after_self(g_cone, v_position, p);
                }
#endif
                c = weight * reflection(d, p, leave, r);
#if defined(DEFER_TRACE)
                if (g_defer) {
                    c = defer_ray(weight);
                }
#endif
            }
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
