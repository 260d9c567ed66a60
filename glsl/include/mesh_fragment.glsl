// Materials: unlit, lambert, and mirror (tint x the probe or the environment in
// the reflected direction, no Fresnel).
#include "shading.glsl"

#if defined(STATIC_INDEXING)
#include "static_index.glsl"
#else
vec3 sample_probe(int i, vec3 dir) {
    return textureLod(probes[i], dir, 0.0).rgb;
}
vec3 sample_texture(int i, vec2 uv) {
    return texture(textures[i], uv).rgb;
}
#endif

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec2 v_uv;
layout(location = 3) flat in uint v_pass;

layout(location = 0) out vec4 out_color;

void main() {
    Draw d = draws[pc.draw_index];
    vec3 n = normalize(v_normal);
    vec3 c;
    if (d.params.x == MATERIAL_MIRROR) {
        // The pass origin is the eye, so the view vector is the position itself.
        vec3 r = reflect(normalize(v_position), n);
        c = d.color.rgb * (d.params.z >= 0 ? sample_probe(d.params.z, r) : env_radiance(r));
    } else {
        vec3 base = d.color.rgb;
        if (d.params.y >= 0) {
            base *= sample_texture(d.params.y, v_uv);
        }
        c = d.params.x == MATERIAL_LAMBERT ? lambert(base, n, v_position, passes[v_pass]) : base;
    }
    out_color = vec4(c, 1.0);
}
