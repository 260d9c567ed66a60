// Shading along a traced ray: what the reference computes for every pixel and
// what lookup "trace" computes for every mirror pixel. Positions are relative
// to the main camera's eye (the BVH and views[0] are). Without GGX_SAMPLING
// (the technique's) the includer has raster.glsl's DFG table.
#ifndef TRACE_GLSL
#define TRACE_GLSL

#include "shading.glsl"
#include "bvh.glsl"
#if defined(GGX_SAMPLING)
#include "ggx.glsl"
#endif

#if defined(STATIC_INDEXING)
#include "static_index.glsl"
#else
vec3 sample_texture_lod(int i, vec2 uv) {
    return textureLod(textures[i], uv, 0.0).rgb;
}
#endif

// Whether the first hit of the last trace_radiance call was a mirror (the
// reference's mask of mirror pixels).
bool g_first_hit_mirror = false;

// Radiance along o + t d with `left` reflections allowed: a mirror hit with
// none left shows the environment in the reflected direction.
vec3 trace_radiance(vec3 o, vec3 d, int left) {
    vec3 throughput = vec3(1.0);
    g_first_hit_mirror = false;
    for (bool first = true;; first = false) {
        Hit h;
        if (!trace(o, d, 3.0e38, h)) {
            return throughput * env_radiance(d);
        }
        Triangle tr = tris[h.tri];
        Material m = materials[floatBitsToUint(tr.p[0].w)];
        if (first) {
            g_first_hit_mirror = m.params.x == MATERIAL_MIRROR;
        }
        float w = 1.0 - h.u - h.v;
        vec3 n = normalize(tr.n[0].xyz * w + tr.n[1].xyz * h.u + tr.n[2].xyz * h.v);
        vec3 p = o + d * h.t;
        if (m.params.x == MATERIAL_MIRROR) {
            vec3 r = reflect(d, n);
            vec3 weight = mirror_reflectance(m, dot(-d, n));
#if defined(GGX_SAMPLING)
            float roughness = intBitsToFloat(m.params.w);
            if (roughness > 0.0 && dot(-d, n) > 0.0) {
                // One sample of the GGX lobe: a visible microfacet normal h,
                // reflected about; weight F(wo.h) G1(wi) (ggx.glsl).
                float u1 = rand(g_seed);
                float u2 = rand(g_seed);
                vec3 h = sample_ggx_vndf(-d, n, roughness * roughness, u1, u2);
                r = reflect(d, h);
                float cos_i = dot(r, n);
                if (cos_i <= 0.0) {
                    return vec3(0.0);
                }
                weight = mirror_reflectance(m, dot(-d, h)) * smith_g1(cos_i, roughness * roughness);
            }
#else
            float roughness = intBitsToFloat(m.params.w);
            if (roughness > 0.0 && left <= 0) {
                // A rough mirror with no reflection left: the environment
                // over its lobe times its directional albedo (the split
                // sum), as a rough mirror with no probe yet shows it and as
                // the reference's GGX samples with no bounce left average
                // it. With reflections left it reflects sharply: one ray
                // cannot carry a lobe.
                vec3 albedo = rough_albedo(m, max(dot(-d, n), 0.0), roughness);
                return throughput * albedo * env_prefiltered(dominant_direction(n, r, roughness), roughness);
            }
#endif
            throughput *= weight;
            if (left <= 0) {
                return throughput * env_radiance(r);
            }
            left -= 1;
            vec3 g = normalize(cross(tr.p[1].xyz - tr.p[0].xyz, tr.p[2].xyz - tr.p[0].xyz));
            o = p + g * ray_offset(p);
            d = r;
            continue;
        }
        vec3 base = m.color.rgb;
        if (m.params.y >= 0) {
            vec2 uv = tr.uv01.xy * w + tr.uv01.zw * h.u + tr.uv2.xy * h.v;
            base *= sample_texture_lod(m.params.y, uv);
        }
        vec3 c = m.params.x == MATERIAL_LAMBERT ? lambert(base, n, p, views[0]) : base;
        return throughput * c;
    }
}

#endif
