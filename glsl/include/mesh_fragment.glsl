// Materials: unlit, lambert, and mirror (tint x what the reflected ray sees, no
// Fresnel). A mirror looks its probe up by `lookup`; with TRACE defined (lookup
// "trace", main pass) it traces the ray instead. Alpha holds the distance from
// the view origin, which the distance lookup searches in probes.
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
    const int STEPS = 24;
    const int REFINE = 5;
    vec3 x = p - d.probe.xyz;
    float t_max = frame.scene.y * 2.0;
    float t0 = 0.0;
    float f0 = sample_probe4(slot, d.params.w, x).a - length(x);
    for (int k = 1; k <= STEPS; ++k) {
        float s = float(k) / float(STEPS);
        float t1 = t_max * s * s;
        vec3 q = x + r * t1;
        float f1 = sample_probe4(slot, d.params.w, q).a - length(q);
        if (f1 <= 0.0 && f0 > 0.0) {
            for (int i = 0; i < REFINE; ++i) {
                float tm = t0 + (t1 - t0) * f0 / (f0 - f1);
                vec3 qm = x + r * tm;
                float fm = sample_probe4(slot, d.params.w, qm).a - length(qm);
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

vec3 reflection(Draw d, vec3 p, vec3 n, vec3 r) {
    int slot = d.params.y;
    if (slot >= 0) {
        vec3 dir = r;
        if (d.params.z == LOOKUP_BOX) {
            dir = box_direction(d, p, r);
        } else if (d.params.z == LOOKUP_DISTANCE) {
            dir = distance_direction(slot, d, p, r);
        }
        return sample_probe4(slot, d.params.w, dir).rgb;
    }
#if defined(TRACE)
    if (slot == REFLECT_TRACE) {
        return trace_radiance(p + n * frame.scene.x, r, int(d.probe.w));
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
        c = m.color.rgb * reflection(d, v_position, n, r);
    } else {
        vec3 base = m.color.rgb;
        if (m.params.y >= 0) {
            base *= sample_texture(m.params.y, v_uv);
        }
        c = m.params.x == MATERIAL_LAMBERT ? lambert(base, n, v_position, views[v_view]) : base;
    }
    out_color = vec4(c, length(v_position));
}
